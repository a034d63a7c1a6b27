"""Hopf points of straight running in the speed: detection, refinement, classification.

Contract (after scipy's ``solve_ivp``): :func:`find_hopf_points` returns :class:`HopfPoint`
results carrying ``converged`` and ``message``; a failed refinement is reported, never raised, and
numeric fields are never NaN (None where no number exists). Invalid arguments raise
:class:`~dynamics.errors.ParameterError`. l1 conventions: :mod:`dynamics.linear.lyapunov`.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import ParameterError
from ..model import Model
from ..params import ParamSet
from ..units import KMH
from .core import (
    eigenpair_residual,
    match_eigenvalues,
    parameter_vector,
    rest_eigenvalues,
    rest_jacobian,
    rest_jacobian_dv,
    rest_jacobian_expr,
)
from .lyapunov import eigvecs, forms_of, lyapunov, normalise

__all__ = ["HopfPoint", "find_hopf_points", "small_cycle_amplitude"]


@dataclass
class HopfPoint:
    """A Hopf point of straight running (x = 0) in the speed.

    speed (m/s), speed_kmh, omega (rad/s), frequency_hz: location and linear frequency.
    direction: "stability_lost" / "stability_regained" as speed increases, i.e. the sign of
    d Re λ / dv of this complex pair. dre_dv: that derivative (1/s per m/s), Re(⟨p, J_v q⟩).
    first_lyapunov: l1 = Re c1/ω (Kuznetsov's formula, ⟨q, q⟩ = 1 over the SI state vector;
    unit 1/[x]², i.e. 1/rad² for kingpin angles; multiply by ω for Re c1 in 1/(s·rad²)).
    kind: "supercritical" (l1 < 0), "subcritical" (l1 > 0), "degenerate" (|l1| within tolerance)
    or None if l1 could not be computed. eigenvector q, adjoint p: (nx,) complex, normalised as
    above. other_unstable: number of other eigenvalues with Re λ > 0 there; 0 means straight
    running itself changes stability, otherwise the cycle born here is unstable whatever l1.
    converged/message: status of the Newton refinement; if it failed, speed and omega are the
    grid estimates and the derived fields are None.
    """

    speed: float
    speed_kmh: float
    omega: float
    frequency_hz: float
    friction: str
    direction: str
    first_lyapunov: float | None
    kind: str | None
    converged: bool
    message: str
    dre_dv: float | None = None
    other_unstable: int | None = None
    iterations: int = 0
    eigenvector: np.ndarray | None = field(default=None, repr=False)
    adjoint: np.ndarray | None = field(default=None, repr=False)
    state_names: tuple[str, ...] = field(default=(), repr=False)


_NEWTON: weakref.WeakKeyDictionary[Model, ca.Function] = weakref.WeakKeyDictionary()
_FORMS: weakref.WeakKeyDictionary[Model, object] = weakref.WeakKeyDictionary()


def _newton_fn(model: Model) -> ca.Function:
    """(z, pm, c_re, c_im) -> (residual, d residual / dz) of the Hopf system in
    z = [v, ω, Re w, Im w]: the eigen-pair equations with σ = 0 and the speed unknown."""
    if model in _NEWTON:
        return _NEWTON[model]
    nx, n = model.nx, model.n_params
    z = ca.SX.sym("z", 2 * nx + 2)
    pm, cr, ci = ca.SX.sym("pm", n), ca.SX.sym("cr", nx), ca.SX.sym("ci", nx)
    v, om = z[0], z[1]
    jz = rest_jacobian_expr(model, ca.vertcat(pm, v))
    res = eigenpair_residual(jz, ca.vertcat(z[2:], 0.0, om), cr, ci)
    fn = ca.Function("hopf_newton", [z, pm, cr, ci], [res, ca.jacobian(res, z)])
    _NEWTON[model] = fn
    return fn


def _forms(model: Model):
    if model not in _FORMS:
        _FORMS[model] = forms_of(model.f)
    return _FORMS[model]


def _scan(model, ps, speeds, friction):
    """Sign changes of Re λ along tracked complex pairs: [(k, λ_k, λ_k+1)]."""
    lams = rest_eigenvalues(model, ps, speeds, friction)
    found = []
    for k in range(len(speeds) - 1):
        a, b = lams[k], lams[k + 1]
        for i, j in match_eigenvalues(a, b):
            la, lb = a[i], b[j]
            if la.imag > 0 and lb.imag > 0 and (la.real <= 0 < lb.real or lb.real <= 0 < la.real):
                found.append((k, la, lb))
    return found


def _newton(model: Model, pm, v0, om0, w0, tol, max_iter):
    """Newton on the Hopf system; returns (z, iterations, error message or '')."""
    fn = _newton_fn(model)
    c = w0 / np.vdot(w0, w0)  # cᴴ w0 = 1
    z = np.concatenate([[v0, om0], w0.real, w0.imag])
    for it in range(1, max_iter + 1):
        r, jz = (np.asarray(m) for m in fn(z, pm, c.real, c.imag))
        try:
            dz = np.linalg.solve(jz, -r.ravel())
        except np.linalg.LinAlgError:
            return z, it, "singular augmented Jacobian"
        z = z + dz
        if not np.all(np.isfinite(z)):
            return z, it, "non-finite Newton iterate"
        w = np.linalg.norm(z[2:])
        small = np.abs(dz[:2]) <= tol * (1.0 + np.abs(z[:2]))
        if small.all() and np.linalg.norm(dz[2:]) <= tol * max(w, 1e-300):
            return z, it, ""
    return z, max_iter, f"no convergence in {max_iter} Newton iterations (|dv| = {abs(dz[0]):.2e})"


def find_hopf_points(
    model: Model,
    ps: ParamSet | None,
    v_min_ms: float,
    v_max_ms: float,
    friction: str = "excluded",
    n_grid: int = 201,
    tol: float = 1e-11,
    max_iter: int = 30,
    degenerate_rtol: float = 1e-6,
) -> list[HopfPoint]:
    """Hopf points of x = 0 in [v_min_ms, v_max_ms] (m/s), sorted by speed.

    A grid of ``n_grid`` speeds is scanned for sign changes of Re λ along complex pairs (tracked
    between neighbouring speeds by optimal assignment); each is refined by Newton on the
    eigen-pair equations J(v) w = iω w, cᴴw = 1 (real form, unknowns v, ω, Re w, Im w; exact
    CasADi derivatives incl. dJ/dv) to relative ``tol``. Two crossings of one pair within one grid
    cell are not seen. kind is "degenerate" when |l1| <= degenerate_rtol · (sum of the magnitudes
    of the terms of Kuznetsov's formula). With friction "included" the friction law's |θ̇| kink
    sits at x = 0: l1 then uses CasADi's derivative convention (d|u|/du = 0 at 0) and misses the
    non-smooth quadratic term.
    """
    if not (0.0 <= v_min_ms < v_max_ms and math.isfinite(v_max_ms)):
        raise ParameterError("speed", f"need 0 <= v_min < v_max, got {v_min_ms}, {v_max_ms}")
    if n_grid < 2:
        raise ParameterError("n_grid", f"must be >= 2, got {n_grid}")
    speeds = np.linspace(v_min_ms, v_max_ms, int(n_grid))
    h = speeds[1] - speeds[0]
    pm = parameter_vector(model, ps, v_min_ms, friction)[:-1]
    points: list[HopfPoint] = []
    for k, la, lb in _scan(model, ps, speeds, friction):
        s = la.real / (la.real - lb.real)
        guess = (float(speeds[k] + s * h), float(la.imag + s * (lb.imag - la.imag)))
        bracket = (speeds[k] - 0.5 * h, speeds[k + 1] + 0.5 * h)
        hp = _refine(model, pm, friction, guess, lb.real > la.real, bracket, tol, max_iter)
        if hp.converged:
            _classify(model, hp, pm, friction, degenerate_rtol)
        points.append(hp)
    points.sort(key=lambda hp: hp.speed)
    unique: list[HopfPoint] = []
    for hp in points:  # Newton may reach one point from two neighbouring brackets
        prev = unique[-1] if unique else None
        if (
            prev
            and hp.converged
            and prev.converged
            and math.isclose(hp.speed, prev.speed, rel_tol=1e-8)
            and math.isclose(hp.omega, prev.omega, rel_tol=1e-8)
        ):
            continue
        unique.append(hp)
    return unique


def _refine(model, pm, friction, guess, lost, bracket, tol, max_iter) -> HopfPoint:
    """Newton refinement of a grid estimate (v, ω); a failure is returned, not raised."""
    v_est, om_est = guess
    lam, vec = np.linalg.eig(rest_jacobian(model, np.append(pm, v_est)))
    j = int(np.argmin(np.abs(lam - 1j * om_est)))
    z, it, err = _newton(model, pm, v_est, lam[j].imag, vec[:, j], tol, max_iter)
    v, om = float(z[0]), float(z[1])
    if not err and not bracket[0] <= v <= bracket[1]:
        err = f"Newton left the grid bracket (v = {v / KMH:.6g} km/h)"
    if not err and om <= 0:
        err = f"Newton converged to a non-positive frequency ({om:.3g} rad/s)"
    if err:
        v, om = v_est, om_est
    w = z[2 : 2 + model.nx] + 1j * z[2 + model.nx :]
    return HopfPoint(
        speed=v,
        speed_kmh=v / KMH,
        omega=om,
        frequency_hz=om / (2 * math.pi),
        friction=friction,
        direction="stability_lost" if lost else "stability_regained",
        first_lyapunov=None,
        kind=None,
        converged=not err,
        message=f"Newton failed: {err}; speed and omega are grid estimates"
        if err
        else f"converged in {it} Newton iterations",
        iterations=it,
        eigenvector=None if err else w / np.linalg.norm(w),
        state_names=model.state_names,
    )


def _classify(model: Model, hp: HopfPoint, pm, friction: str, degenerate_rtol: float) -> None:
    """Fill adjoint, dre_dv, direction, other_unstable, first_lyapunov and kind of hp."""
    pv = np.append(pm, hp.speed)
    a = rest_jacobian(model, pv)
    q, padj = normalise(hp.eigenvector, eigvecs(a, hp.omega)[1])
    hp.eigenvector, hp.adjoint = q, padj
    hp.dre_dv = float(np.vdot(padj, rest_jacobian_dv(model, pv) @ q).real)
    if hp.dre_dv != 0:
        hp.direction = "stability_lost" if hp.dre_dv > 0 else "stability_regained"
    lam = np.linalg.eigvals(a)
    rest = np.delete(lam, np.argsort(np.abs(lam - 1j * hp.omega) * np.abs(lam + 1j * hp.omega))[:2])
    hp.other_unstable = int(np.sum(rest.real > 1e-9 * (1.0 + np.abs(rest))))
    try:
        l1, scale = lyapunov(_forms(model), np.zeros(model.nx), pv, a, hp.omega, q, padj)
    except np.linalg.LinAlgError:
        hp.message += "; l1 not computed: Jacobian singular (another eigenvalue at 0)"
        return
    hp.first_lyapunov = l1
    if abs(l1) <= degenerate_rtol * scale:
        hp.kind = "degenerate"
    else:
        hp.kind = "supercritical" if l1 < 0 else "subcritical"
    if friction == "included" and any(pv[model.index(n)] for n in model.friction_params):
        hp.message += "; friction included: l1 ignores the |θ̇| kink of the friction law at x = 0"


def small_cycle_amplitude(hopf: HopfPoint, speed_ms: float) -> np.ndarray | None:
    """Normal-form amplitude per state of the small limit cycle at ``speed_ms`` (m/s), (nx,).

    First order in √|v − v_H|: |z|² = −μ'(v − v_H) / (ω l1) with μ' = ``hopf.dre_dv``, and state i
    oscillates as 2 Re(z q_i), amplitude 2|q_i||z| (SI state units; rad for kingpin angles).
    None if no small cycle is predicted there (wrong side, l1 not available or degenerate, or the
    Hopf point did not converge).
    """
    if (
        not hopf.converged
        or hopf.first_lyapunov is None
        or hopf.kind == "degenerate"
        or hopf.dre_dv is None
        or hopf.eigenvector is None
    ):
        return None
    r2 = -hopf.dre_dv * (speed_ms - hopf.speed) / (hopf.omega * hopf.first_lyapunov)
    if not r2 > 0:
        return None
    return 2.0 * np.abs(hopf.eigenvector) * math.sqrt(r2)
