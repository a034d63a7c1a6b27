"""Property-based robustness of the numerical core over the whole parameter schema.

Any finite, in-range parameter set gives a result or a reported numerical failure with a
reason: never an exception, a hang, or NaN in a result. Out-of-range and non-finite values are
rejected naming the field.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dynamics import ParameterError, get_model, list_models
from dynamics.simulate import steady_state
from dynamics.sweep import run_sweep

MODELS = list_models()


def _value(spec):
    """Strategy over a spec's valid range: log-uniform for wide positive ranges."""
    lo, hi = spec.lo, spec.hi
    if lo > 0 and hi / lo > 100:
        return st.floats(math.log(lo), math.log(hi)).map(lambda z: min(hi, max(lo, math.exp(z))))
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


@st.composite
def param_sets(draw, model_name):
    model = get_model(model_name)
    chosen = draw(st.lists(st.sampled_from(model.params), min_size=1, max_size=6, unique=True))
    return {s.name: draw(_value(s)) for s in chosen}


@pytest.mark.parametrize("model_name", MODELS)
def test_random_in_range_parameters_never_raise_or_nan(model_name):
    model = get_model(model_name)

    @settings(
        max_examples=25,
        deadline=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(over=param_sets(model_name), v_kmh=st.floats(0.0, 250.0), exc=st.floats(0.1, 20.0))
    def check(over, v_kmh, exc):
        ps = model.param_set(over)
        x0 = model.excite(math.radians(exc), ps)[None]
        p = model.pvec(ps, v_kmh / 3.6)[None]
        res = steady_state(model, x0, p, t_min=2.0, window=1.0, t_max=2.0, max_seconds=5.0)
        assert np.all(np.isfinite(res.amplitude)) and np.all(np.isfinite(res.half_p2p))
        assert res.message[0]
        if res.failed[0]:
            assert not res.converged[0] and res.amplitude[0].max() == 0.0

    check()


@pytest.mark.parametrize("model_name", MODELS)
def test_stiff_or_degenerate_sets_do_not_hang(model_name):
    """Extreme corners of the ranges: stiffest springs, lightest inertias."""
    model = get_model(model_name)
    over = {}
    for s in model.params:
        if s.unit.startswith("N") and "/" in s.unit and "s" not in s.unit.split("/")[0]:
            over[s.name] = s.hi  # stiffnesses at their maximum
        if s.unit == "kg·m²":
            over[s.name] = s.lo  # inertias at their minimum
    ps = model.param_set(over)
    x0 = model.excite(math.radians(5.0), ps)[None]
    res = steady_state(
        model, x0, model.pvec(ps, 20.0)[None], t_min=2.0, window=1.0, t_max=2.0, max_seconds=5.0
    )
    assert res.failed[0] and res.message[0].startswith(("diverged", "stopped"))
    assert np.all(np.isfinite(res.amplitude))


@pytest.mark.parametrize("model_name", MODELS)
@settings(max_examples=40, deadline=None, derandomize=True)
@given(data=st.data())
def test_out_of_range_and_nonfinite_are_rejected_naming_the_field(model_name, data):
    model = get_model(model_name)
    spec = data.draw(st.sampled_from(model.params))
    bad = data.draw(
        st.one_of(
            st.sampled_from([math.nan, math.inf, -math.inf]),
            st.floats(spec.hi, 1e12, exclude_min=True),
            st.floats(-1e12, spec.lo, exclude_max=True),
        )
    )
    name = spec.edge_name
    value = spec.to_edge(bad) if math.isfinite(bad) else bad
    with pytest.raises(ParameterError) as err:
        model.param_set({name: value})
    assert err.value.field == name


def test_sweep_failures_are_data(dual):
    """A diverging step size fails every case, reported per case with its reason, no NaN."""
    rep = run_sweep(dual, dual.param_set(), [40.0, 65.0], (10.0,), dt=6e-3)
    assert len(rep.failures) == 2
    assert all(f.reason.startswith("diverged") for f in rep.failures)
    assert rep.amplitude_deg["theta1"] == [[None], [None]]
    assert rep.max_swing_deg["axle1"] == 0.0
