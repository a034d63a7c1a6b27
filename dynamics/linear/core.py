"""The linearisation of straight running: parameter vector, Jacobian at x = 0, spectra, margin.

Everything derives from the model's single CasADi definition (exact derivatives, no finite
differences). This module holds the one definition of each of:

* the **friction treatment** of a linearisation: "excluded" sets every ``model.friction_params``
  entry to 0 (the mechanism's intrinsic shimmy tendency), "included" keeps the smoothed law;
* the **Jacobian at x = 0** as a function of the full parameter vector (or of any CasADi
  expression for it, which is how the optimizer makes design variables symbolic);
* the **eigen-pair equations** J w = (σ + iω) w, cᴴw = 1, shared by the Hopf refinement and the
  optimizer's IPOPT margin constraints;
* **eigen-pair tracking** between neighbouring speeds (optimal assignment of eigenvalues);
* the **margin**: the *shimmy modes* are the oscillatory eigenvalues (|Im λ| > OMEGA_MIN); the
  margin over a speed range is −max Re λ over those modes and speeds (1/s), friction excluded.
  A positive margin ε means every shimmy mode decays at least like e^(−εt).
"""

from __future__ import annotations

import math
import os
import weakref
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import linear_sum_assignment

from ..csim import omp_threads
from ..errors import ParameterError
from ..model import Model
from ..params import ParamSet
from ..units import KMH

__all__ = [
    "FRICTION_MODES",
    "OMEGA_MIN",
    "MARGIN_TOL",
    "NO_SHIMMY_MODE",
    "HopfMargin",
    "parameter_vector",
    "exclude_friction",
    "rest_jacobian",
    "rest_jacobians",
    "rest_eigenvalues",
    "rest_jacobian_expr",
    "eigenpair_residual",
    "eigenvalues",
    "spectral_abscissa",
    "stacked_eigvals",
    "shimmy_abscissa",
    "hopf_margin",
    "match_eigenvalues",
]

FRICTION_MODES = ("excluded", "included")
#: Eigenvalues with |Im λ| at or below this (rad/s) are not shimmy modes (slip relaxation, drift).
OMEGA_MIN = 0.5
#: Absolute tolerance (1/s) of every margin comparison (IPOPT meets its constraints to ~1e-9).
MARGIN_TOL = 1e-6
#: Abscissa (1/s) reported where a matrix has no shimmy mode at all: very stable.
NO_SHIMMY_MODE = -1e3


# --------------------------------------------------------------------------- parameters
def exclude_friction(model: Model, pvec: np.ndarray) -> np.ndarray:
    """Copy of a full parameter vector (np_full,) with every friction parameter set to 0."""
    out = np.array(pvec, dtype=float)
    for name in model.friction_params:
        out[model.index(name)] = 0.0
    return out


def parameter_vector(
    model: Model, ps: ParamSet | None, speed_ms: float, friction: str = "excluded"
) -> np.ndarray:
    """Full parameter vector (np_full,) at a speed (m/s) for a friction treatment."""
    if friction not in FRICTION_MODES:
        raise ParameterError("friction", f"must be one of {FRICTION_MODES}, got {friction!r}")
    pv = model.pvec(ps if ps is not None else model.param_set(), float(speed_ms))
    return exclude_friction(model, pv) if friction == "excluded" else pv


# --------------------------------------------------------------------------- symbolic pieces
@dataclass
class _Sym:
    jac0: ca.Function  # p_full -> J(x=0), (nx, nx)
    jac0_v: ca.Function  # p_full -> dJ/dv at x = 0, (nx, nx)


_CACHE: weakref.WeakKeyDictionary[Model, _Sym] = weakref.WeakKeyDictionary()


def rest_jacobian_expr(model: Model, p_expr: ca.SX | None = None) -> ca.SX:
    """J = ∂f/∂x at x = 0 as an SX expression of the full parameter vector (nx, nx).

    p_expr: an SX expression (np_full,) substituted for the parameter vector (e.g. constants with
    the design variables and the speed left symbolic); None keeps the model's own symbol.
    """
    x, pf, xdot, _ = model.symbols
    jac = ca.substitute(ca.jacobian(xdot, x), x, ca.DM.zeros(model.nx))
    return jac if p_expr is None else ca.substitute(jac, pf, p_expr)


def _sym(model: Model) -> _Sym:
    if model in _CACHE:
        return _CACHE[model]
    _, pf, _, _ = model.symbols
    nx = model.nx
    jac = rest_jacobian_expr(model)
    jac_v = ca.reshape(ca.jacobian(ca.vec(jac), pf[model.n_params]), nx, nx)
    out = _Sym(ca.Function("jac0", [pf], [jac]), ca.Function("jac0_v", [pf], [jac_v]))
    _CACHE[model] = out
    return out


def rest_jacobian(model: Model, pvec: np.ndarray) -> np.ndarray:
    """Numeric Jacobian at x = 0 for one full parameter vector, shape (nx, nx)."""
    return np.asarray(_sym(model).jac0(np.asarray(pvec, dtype=float)))


def rest_jacobian_dv(model: Model, pvec: np.ndarray) -> np.ndarray:
    """dJ/dv at x = 0 (exact), shape (nx, nx), per m/s."""
    return np.asarray(_sym(model).jac0_v(np.asarray(pvec, dtype=float)))


def rest_jacobians(model: Model, P: np.ndarray) -> np.ndarray:
    """Jacobians at x = 0 for parameter vectors P (n, np_full), shape (n, nx, nx)."""
    n, nx = P.shape[0], model.nx
    out = np.asarray(_sym(model).jac0(P.T))  # n-fold input: (nx, nx·n) column blocks
    return out.reshape(nx, n, nx).transpose(1, 0, 2)


def eigenpair_residual(J, z, cr, ci):
    """Real form of J w = (σ + iω) w and cᴴw = 1 for z = [Re w, Im w, σ, ω] (2nx + 2,).

    J (nx, nx) SX; cr, ci (nx,): real and imaginary part of c, which fixes scale and phase of w
    (c = w0/|w0|² for an initial guess w0); numbers or symbols. Returns the residual (2nx + 2,).
    A Hopf point is the case σ = 0 with the speed among the unknowns.
    """
    nx = J.shape[0]
    wr, wi, s, om = z[:nx], z[nx : 2 * nx], z[2 * nx], z[2 * nx + 1]
    cr, ci = ca.vec(cr), ca.vec(ci)
    return ca.vertcat(
        ca.mtimes(J, wr) - s * wr + om * wi,
        ca.mtimes(J, wi) - s * wi - om * wr,
        ca.dot(cr, wr) + ca.dot(ci, wi) - 1.0,
        ca.dot(cr, wi) - ca.dot(ci, wr),
    )


# --------------------------------------------------------------------------- spectra and margin
#: Matrices per thread below which :func:`stacked_eigvals` stays on one thread.
EIGVALS_PER_THREAD_MIN = 32
_EIG_POOL: dict[int, ThreadPoolExecutor] = {}
os.register_at_fork(after_in_child=_EIG_POOL.clear)  # a forked child has none of the threads


def stacked_eigvals(A: np.ndarray, nthreads: int | None = None) -> np.ndarray:
    """Eigenvalues of a stack of square matrices A (..., n, n), shape (..., n) complex: the
    same values as ``np.linalg.eigvals(A)`` (LAPACK per matrix, in its order), with a large
    stack split into equal parts over up to ``omp_threads(nthreads)`` threads (NumPy releases
    the GIL in LAPACK; 4000 matrices of 22 x 22 take 0.13 s on two threads instead of 0.23 s)."""
    A = np.asarray(A)
    n_mat = int(np.prod(A.shape[:-2]))
    nt = min(omp_threads(nthreads), n_mat // EIGVALS_PER_THREAD_MIN)
    if nt <= 1:
        return np.linalg.eigvals(A)
    if nt not in _EIG_POOL:
        _EIG_POOL[nt] = ThreadPoolExecutor(nt, thread_name_prefix="eigvals")
    parts = _EIG_POOL[nt].map(np.linalg.eigvals, np.array_split(A.reshape(-1, *A.shape[-2:]), nt))
    return np.concatenate(list(parts)).reshape(A.shape[:-1])


def rest_eigenvalues(
    model: Model,
    ps: ParamSet | None,
    speeds_ms: Sequence[float] | np.ndarray,
    friction: str = "excluded",
) -> np.ndarray:
    """Eigenvalues (1/s) of the Jacobian at x = 0, shape (n_speeds, nx) complex, in LAPACK's
    order (one mapped Jacobian call, one stacked eigvals)."""
    speeds = np.atleast_1d(np.asarray(speeds_ms, dtype=float))
    if speeds.size == 0:
        return np.zeros((0, model.nx), dtype=complex)
    P = np.array([parameter_vector(model, ps, v, friction) for v in speeds])
    return stacked_eigvals(rest_jacobians(model, P))


def eigenvalues(
    model: Model,
    ps: ParamSet | None,
    speeds_ms: Sequence[float] | np.ndarray,
    friction: str = "excluded",
) -> np.ndarray:
    """Eigenvalues (1/s) of the Jacobian at x = 0, shape (n_speeds, nx) complex.

    speeds_ms: speeds (m/s). Each row is sorted by decreasing real part (then imaginary part).
    """
    lam = rest_eigenvalues(model, ps, speeds_ms, friction)
    order = np.lexsort((-lam.imag, -lam.real), axis=-1)
    return np.take_along_axis(lam, order, axis=-1)


def spectral_abscissa(
    model: Model,
    ps: ParamSet | None,
    speeds_ms: Sequence[float] | np.ndarray,
    friction: str = "excluded",
) -> np.ndarray:
    """max Re λ (1/s) of the Jacobian at x = 0 per speed, over all modes, shape (n_speeds,)."""
    return eigenvalues(model, ps, speeds_ms, friction)[:, 0].real


def shimmy_abscissa(lam: np.ndarray) -> np.ndarray:
    """max Re λ over the shimmy modes (|Im λ| > OMEGA_MIN) along the last axis, shape lam[..., 0].

    A set without any shimmy mode gives :data:`NO_SHIMMY_MODE`.
    """
    re = np.where(np.abs(lam.imag) > OMEGA_MIN, lam.real, -np.inf).max(axis=-1)
    return np.where(np.isfinite(re), re, NO_SHIMMY_MODE)


@dataclass(frozen=True)
class HopfMargin:
    """The margin of straight running over a speed grid, friction excluded.

    margin (1/s) = −abscissa; abscissa: max Re λ of the shimmy modes over the speeds; margin > 0
    means straight running is linearly stable at every given speed. speed (m/s) / speed_kmh:
    where the maximum sits; frequency_hz: that mode's frequency.
    """

    margin: float
    abscissa: float
    speed: float
    speed_kmh: float
    frequency_hz: float


def hopf_margin(
    model: Model, ps: ParamSet | None, speeds_ms: Sequence[float] | np.ndarray
) -> HopfMargin:
    """The margin (see the module docstring) over ``speeds_ms`` (m/s), friction excluded."""
    speeds = np.atleast_1d(np.asarray(speeds_ms, dtype=float))
    if speeds.size == 0:
        raise ParameterError("speeds_ms", "give at least one speed")
    lam = eigenvalues(model, ps, speeds, "excluded")
    absc = shimmy_abscissa(lam)
    k = int(np.argmax(absc))
    osc = np.abs(lam[k].imag) > OMEGA_MIN
    j = int(np.argmax(np.where(osc, lam[k].real, -np.inf))) if osc.any() else 0
    v = float(speeds[k])
    freq = abs(float(lam[k, j].imag)) / (2 * math.pi) if osc.any() else 0.0
    return HopfMargin(-float(absc[k]), float(absc[k]), v, v / KMH, freq)


def match_eigenvalues(a: np.ndarray, b: np.ndarray) -> list[tuple[int, int]]:
    """Track eigenvalues between neighbouring speeds: index pairs (i in a, j in b) of the optimal
    assignment minimising Σ |a_i − b_j| (a, b: (nx,) complex)."""
    rows, cols = linear_sum_assignment(np.abs(a[:, None] - b[None, :]))
    return list(zip(rows.tolist(), cols.tolist()))
