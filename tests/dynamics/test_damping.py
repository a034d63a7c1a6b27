"""The friction's viscous equivalent at zero rate: the friction-included linearisation of
straight running is the friction-excluded one with each kingpin damping raised by M·μs·σr,
and a Hopf point (a small cycle's birth) exists exactly when M·μs·σr is below the critical
added damping c*."""

from __future__ import annotations

import numpy as np

from dynamics import KMH, get_model
from dynamics.linear import equilibrium_stability, parameter_vector, rest_jacobian
from dynamics.linear.damping import critical_added_damping

DAMPERS = ("c_l1", "c_l2")


def _mu(model, ps, mu):
    return ps.copy(**dict.fromkeys(model.adhesion_params, mu))


def test_friction_linearises_to_added_kingpin_damping():
    model = get_model("dual_axle_9dof")
    ps = model.param_set()
    v = ps.values
    cf = v["M"] * v["mu_s"] * v["sigma_r"]
    bumped = ps.copy(**{n: v[n] + cf for n in DAMPERS})
    for speed in (10.0, 60.0):
        a = rest_jacobian(model, parameter_vector(model, ps, speed * KMH, "included"))
        b = rest_jacobian(model, parameter_vector(model, bumped, speed * KMH, "excluded"))
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9)


def test_hopf_exists_iff_viscous_equivalent_below_critical():
    model = get_model("dual_axle_9dof")
    ps = _mu(model, model.param_set(), 0.4)
    cd = critical_added_damping(model, ps, np.arange(10.0, 60.0, 2.0) * KMH, DAMPERS)
    assert 0 < cd.c_max < 1e3
    s_crit = cd.c_max / (ps.values["M"] * ps.values["mu_s"])

    def hopf(factor):
        q = ps.copy(sigma_r=factor * s_crit)
        return equilibrium_stability(model, q, 1.0 * KMH, 120.0 * KMH, n=60).hopf

    assert hopf(0.8), "below the threshold straight running loses stability"
    assert not hopf(1.25), "above it the friction's damping keeps it stable"
    # the spec default is far above: no Hopf point with friction included
    assert ps.values["M"] * ps.values["mu_s"] * ps.values["sigma_r"] > 10 * cd.c_max
