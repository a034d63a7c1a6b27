"""The AUTO-07p equation file of bench/auto07p.py against the model's own right-hand side.

The generated C is compiled with a two-line stand-in for AUTO's ``auto_f2c.h`` (the types it
uses) and called through ctypes: FUNC must give ``model.rhs`` and DFDU ``model.jac_x`` at random
states, and DFDP must be the derivative with respect to speed in km/h and caster in degrees
(checked by central differences of ``model.rhs`` in SI units, so a wrong unit factor fails).
When AUTO's own header is installed the file must also compile against it.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from bench import auto07p
from dynamics.units import DEG, KMH

CC = shutil.which("gcc") or shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (gcc) to build the file")

STUB_HEADER = """typedef int integer;
typedef double doublereal;
"""


@pytest.fixture(scope="module")
def setup(dual, tmp_path_factory):
    ps = dual.with_adhesion(dual.param_set(), 0.8)
    src = auto07p.equation_source(dual, ps, v0_kmh=40.0, param="caster")
    d = tmp_path_factory.mktemp("auto_eq")
    (d / "auto_f2c.h").write_text(STUB_HEADER)
    (d / "eq.c").write_text(src)
    lib = d / "eq.so"
    subprocess.run(
        [CC, "-O1", "-shared", "-fPIC", f"-I{d}", str(d / "eq.c"), "-o", str(lib)],
        check=True,
        capture_output=True,
    )
    so = ctypes.CDLL(str(lib))
    dp = ctypes.POINTER(ctypes.c_double)
    ip = ctypes.POINTER(ctypes.c_int)
    so.func.argtypes = [ctypes.c_int, dp, ip, dp, ctypes.c_int, dp, dp, dp]
    so.func.restype = ctypes.c_int
    return dual, ps, src, so, d


def _call(so, nx: int, u: np.ndarray, par: np.ndarray, ijac: int):
    """FUNC(ndim, u, icp, par, ijac, f, dfdu, dfdp) as AUTO calls it (column-major arrays)."""
    f = np.zeros(nx)
    dfdu = np.zeros(nx * nx)
    dfdp = np.full(nx * 36, np.nan)  # AUTO's NPARX columns; only PAR(1), PAR(2) written
    icp = (ctypes.c_int * 2)(1, 11)
    c = ctypes.c_double
    rc = so.func(
        nx,
        u.ctypes.data_as(ctypes.POINTER(c)),
        icp,
        par.ctypes.data_as(ctypes.POINTER(c)),
        ijac,
        f.ctypes.data_as(ctypes.POINTER(c)),
        dfdu.ctypes.data_as(ctypes.POINTER(c)),
        dfdp.ctypes.data_as(ctypes.POINTER(c)),
    )
    assert rc == 0
    return f, dfdu.reshape(nx, nx, order="F"), dfdp.reshape(nx, 36, order="F")


def _states(nx: int, rng, n: int = 5) -> list[np.ndarray]:
    """Random states of shimmy size: angles ~ 0.05 rad, rates ~ 1 rad/s, slips ~ 0.05 rad."""
    scale = np.r_[np.full(9, 0.05), np.full(9, 1.0), np.full(4, 0.05)][:nx]
    return [scale * rng.standard_normal(nx) for _ in range(n)]


def test_func_and_jacobians_match_the_model(setup):
    model, ps, _, so, _ = setup
    rng = np.random.default_rng(7)
    ic = model.index("caster")
    for v_kmh, caster_deg in ((12.0, 2.5), (65.0, 1.0), (95.0, 6.0)):
        par = np.zeros(36)
        par[0], par[1], par[10] = v_kmh, caster_deg, 0.5  # PAR(11) (period) must be ignored
        p_si = model.pvec(ps.copy(caster=caster_deg * DEG), v_kmh * KMH)
        assert p_si[ic] == pytest.approx(caster_deg * DEG)
        for u in _states(model.nx, rng):
            f0, _, _ = _call(so, model.nx, u, par, 0)
            f, dfdu, dfdp = _call(so, model.nx, u, par, 2)
            rhs = model.rhs(u, p_si)
            np.testing.assert_allclose(f0, rhs, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(f, rhs, rtol=1e-12, atol=1e-9)
            J = np.asarray(model.jac_x(u, p_si))
            np.testing.assert_allclose(dfdu, J, rtol=1e-10, atol=1e-8)
            # d f / d PAR(1) with PAR(1) in km/h; d f / d PAR(2) with PAR(2) in degrees
            for col, (k, step) in enumerate(((len(p_si) - 1, KMH), (ic, DEG))):
                h = 1e-3
                hi, lo = p_si.copy(), p_si.copy()
                hi[k] += h * step
                lo[k] -= h * step
                fd = (model.rhs(u, hi) - model.rhs(u, lo)) / (2 * h)
                np.testing.assert_allclose(dfdp[:, col], fd, rtol=1e-5, atol=1e-6)
            assert np.isnan(dfdp[:, 2:]).all()  # nothing written past PAR(2)


def test_ijac_one_leaves_dfdp_alone(setup):
    model, _, _, so, _ = setup
    par = np.zeros(36)
    par[0], par[1] = 40.0, 2.5
    _, _, dfdp = _call(so, model.nx, np.full(model.nx, 0.01), par, 1)
    assert np.isnan(dfdp).all()


@pytest.mark.skipif(
    not Path("/usr/include/auto_f2c.h").is_file(), reason="AUTO-07p's header not installed"
)
def test_compiles_against_autos_header(setup, tmp_path):
    _, _, src, _, _ = setup
    (tmp_path / "shimmy.c").write_text(src)
    r = subprocess.run(
        [CC, "-O0", "-Wall", "-c", "shimmy.c", "-o", "shimmy.o"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr


# Lines of AUTO-07p 0.9.2 b. files (fort.7) of this problem: a cycle branch (LP = type 5, UZ = -4)
# and a fold curve (two-parameter codes: -54 = UZ, 59 = EP).
B_BRANCH = """   0   NDIM=  22   IPS =   2   IRS =   0   ILP =   1
   0    PT  TY  LAB    PAR(1)             L2-NORM            MAX U(1)           PERIOD
  -1     1   9    1  4.0000000000E+001  2.0540796827E+000  5.1334826027E-002  5.7719480105E-001
  -1     2   0    0  4.0499806990E+001  2.0403605109E+000  5.0760494914E-002  5.7547741552E-001
  -1   -27   5    2  7.1872427173E+001  9.6501260320E-001  2.2281282702E-002  4.7057213339E-001
   1    88  -4    3  4.0000000741E+001  4.6166817096E-001  1.2825819943E-002  5.2532453903E-001
"""
B_FOLD = """   0    PT  TY  LAB    PAR(1)             L2-NORM            PAR(2)              PERIOD
  -2     5  59    6  7.1872439908E+001  9.6502195520E-001  2.5000000000E+000  4.7057262975E-001
  -2    23 -54    7  9.9999999923E+001  9.1000000000E-001  4.6255033782E+000  4.5000000000E-001
"""


def test_parse_b_reads_types_labels_stability_and_named_columns():
    rows = auto07p.parse_b(B_BRANCH)
    assert [r.type for r in rows] == ["EP", "", "LP", "UZ"]
    assert [r.label for r in rows] == [1, 0, 2, 3]
    assert [r.stable for r in rows] == [False, False, True, False]
    assert rows[2].values["PAR(1)"] == pytest.approx(71.872427173)
    assert rows[2].values["MAX U(1)"] == pytest.approx(0.022281282702)
    fold = auto07p.parse_b(B_FOLD)
    assert [r.type for r in fold] == ["EP", "UZ"]
    assert fold[1].values["PAR(2)"] == pytest.approx(4.6255033782)
