"""The SIMD lane kernels (dynamics.cemit), the compiled flows and the early stop of decayed cases.

Kernels are checked against CasADi's own evaluation of the model functions on random states and
parameters (every operation the models use, including the whole vehicle's if_else/fmax code);
the flows' parameter sensitivities against central differences of the value-only flow.
"""

from __future__ import annotations

import ctypes
import math

import casadi as ca
import numpy as np
import pytest

from dynamics import KMH, get_model
from dynamics.cemit import SIMD_DECLS, emit_lane_kernel
from dynamics.csim import compile_source
from dynamics.orbits import get_shooter
from dynamics.simulate import simulate

HARNESS = r"""
void check_f(const double* x, const double* p, double* out) {
  double hp[NH * L + 1];
  shm_f_pre(p, hp);
  shm_f(x, hp, out);
}
"""


@pytest.mark.parametrize("name", ["dual_axle_9dof", "whole_vehicle_7dof"])
def test_lane_kernel_equals_casadi_on_random_cases(name):
    model = get_model(name)
    x, pf, xdot, _ = model.symbols
    fn = ca.Function("f", [x, pf], [ca.densify(xdot)])
    lanes = 8
    k = emit_lane_kernel(fn, "shm_f", lanes)
    assert 0 < k.flops < fn.n_instructions()  # parameter-only work left the lane loop
    src = f"#include <math.h>\n#define L {lanes}\n#define NH {k.n_hoisted}\n"
    lib = ctypes.CDLL(str(compile_source(src + SIMD_DECLS + k.code + HARNESS, f"t_{name}")))
    rng = np.random.default_rng(1)
    ps = model.param_set()
    P = np.array([model.pvec(ps, v * KMH) for v in rng.uniform(5, 120, lanes)])
    P *= rng.uniform(0.8, 1.2, P.shape)  # other designs, too
    X = 0.05 * rng.standard_normal((lanes, model.nx))
    out = np.zeros((model.nx, lanes))
    dp = ctypes.POINTER(ctypes.c_double)
    args = [np.ascontiguousarray(a.T) for a in (X, P)] + [out]
    lib.check_f(*(a.ctypes.data_as(dp) for a in args))
    ref = np.column_stack([np.asarray(model.f(X[i], P[i])).ravel() for i in range(lanes)])
    np.testing.assert_allclose(out, ref, rtol=1e-11, atol=1e-11 * np.abs(ref).max())


def test_flow_parameter_columns_match_central_differences():
    model = get_model("dual_axle_9dof")
    sh = get_shooter(model)
    ps = model.with_adhesion(model.param_set(), 0.8)
    p = model.pvec(ps, 60 * KMH)
    x0 = 0.02 * np.random.default_rng(2).standard_normal(model.nx)
    T, m = 0.3, sh.segments_for(0.3)
    D = np.zeros((model.np_full, 2))
    D[-1, 0] = 1.0
    D[model.index(model.caster_param), 1] = 1.0
    x2, M2, dT2, dD2 = sh.flow_jac(x0, T, p, m, D, ndir=2)
    x1, M1, _, dD1 = sh.flow_jac(x0, T, p, m, D, ndir=1)
    _, M0, _, dD0 = sh.flow_jac(x0, T, p, m, D, ndir=0)
    np.testing.assert_array_equal(M0, M2)  # the state columns do not depend on ndir
    assert not dD0.any() and not dD1[:, 1].any()
    np.testing.assert_array_equal(dD1[:, 0], dD2[:, 0])
    for j in range(2):
        eps = 1e-6 * max(1.0, abs(float(D[:, j] @ p)))
        fd = (sh.flow(x0, T, p + eps * D[:, j], m) - sh.flow(x0, T, p - eps * D[:, j], m)) / (
            2 * eps
        )
        np.testing.assert_allclose(dD2[:, j], fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())
    e = 1e-7
    fdT = (sh.flow(x0, T + e, p, m) - sh.flow(x0, T - e, p, m)) / (2 * e)
    np.testing.assert_allclose(dT2, fdT, rtol=1e-5, atol=1e-7 * np.abs(fdT).max())


def test_decayed_cases_stop_early_and_oscillating_ones_do_not():
    """At 5 km/h a 2 deg excitation decays onto straight running; at 65 km/h 10 deg ends on
    the big cycle. The early stop must only cut the first short, with the same amplitude."""
    model = get_model("dual_axle_9dof")
    ps = model.with_adhesion(model.param_set(), 0.8)
    x0 = np.array([model.excite(math.radians(a), ps) for a in (2.0, 10.0)])
    P = np.array([model.pvec(ps, v * KMH) for v in (5.0, 65.0)])
    floor = math.radians(1e-4)
    on = simulate(model, x0, P, 30.0, stop_decayed=floor)
    off = simulate(model, x0, P, 30.0)
    assert np.all(on.ok) and np.all(off.ok)
    assert 0 < on.t_stop[0] < 30.0 and on.t_stop[1] == -1.0
    a_on = np.maximum(np.abs(on.window_max[:, -1]), np.abs(on.window_min[:, -1]))
    a_off = np.maximum(np.abs(off.window_max[:, -1]), np.abs(off.window_min[:, -1]))
    assert a_on[0].max() < floor and a_off[0].max() < floor
    np.testing.assert_array_equal(a_on[1], a_off[1])
    np.testing.assert_array_equal(on.xf[1], off.xf[1])
