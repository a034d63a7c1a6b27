"""Linear stability of straight running: eigenvalues, Hopf points, first Lyapunov coefficients.

Everything derives from the model's single CasADi definition: the Jacobian at x = 0, its exact
derivative with respect to the speed v, and the 2nd/3rd-derivative multilinear forms B, C
(nested directional derivatives). No finite differences.

Contract (after scipy's ``solve_ivp``): :func:`find_hopf_points` returns :class:`HopfPoint`
results carrying ``converged`` and ``message``; a failed refinement is reported, never raised, and
numeric fields are never NaN (None where no number exists). Invalid arguments raise
:class:`~dynamics.errors.ParameterError`.

Conventions (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., sec. 3.5): with
A = f_x(0), A q = iωq, ⟨q, q⟩ = 1, Aᵀp = −iωp, ⟨p, q⟩ = 1 and ⟨a, b⟩ = āᵀb, the state near the
Hopf point is x ≈ z q + z̄ q̄ and ż = (μ(v) + iω) z + c1 z|z|²; the first Lyapunov coefficient is
l1 = Re c1 / ω. Example: the real form (x1, x2) = (Re u, Im u) of u̇ = (λ + iω)u + (α + iβ)|u|²u
has q = (1, −i)/√2, so u = √2 z, c1 = 2(α + iβ) and l1 = 2α/ω; with the other common choice
q = (1, −i)/2 (z = u) it would be α/ω. Only the sign of l1 and the predicted
cycle amplitude are independent of the normalisation.
"""

from __future__ import annotations

import itertools
import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.optimize import linear_sum_assignment

from .errors import ParameterError
from .model import Model
from .params import ParamSet
from .units import KMH

__all__ = [
    "HopfPoint",
    "HopfMargin",
    "eigenvalues",
    "spectral_abscissa",
    "find_hopf_points",
    "first_lyapunov_coefficient",
    "small_cycle_amplitude",
    "hopf_margin",
]

FRICTION_MODES = ("excluded", "included")


# --------------------------------------------------------------------------- results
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


@dataclass(frozen=True)
class HopfMargin:
    """Friction-excluded spectral abscissa (1/s) maximised over speeds, and where (m/s, km/h).

    abscissa < 0 means straight running is linearly stable at every given speed.
    frequency_hz: frequency of the eigenvalue attaining it (0 for a real eigenvalue).
    """

    abscissa: float
    speed: float
    speed_kmh: float
    frequency_hz: float


# --------------------------------------------------------------------------- symbolic pieces
@dataclass
class _Sym:
    jac0: ca.Function  # p_full -> J(x=0), (nx, nx)
    jac0_v: ca.Function  # p_full -> dJ/dv (x=0), (nx, nx)
    newton: ca.Function  # (z, pm, c_re, c_im) -> (residual, d residual / dz)
    forms: _Forms


@dataclass
class _Forms:
    jac: ca.Function  # (x, p) -> f_x
    b: ca.Function  # (x, p, u, w) -> B(u, w)
    c: ca.Function  # (x, p, u, w, s) -> C(u, w, s)


_CACHE: weakref.WeakKeyDictionary[Model, _Sym] = weakref.WeakKeyDictionary()


def _forms_of(f: ca.Function) -> _Forms:
    """Jacobian and 2nd/3rd directional-derivative forms of f(x, p) as CasADi Functions."""
    sym = ca.SX if f.is_a("SXFunction") else ca.MX
    x = sym.sym("x", f.size1_in(0))
    p = sym.sym("p", f.size1_in(1))
    u, w, s = (sym.sym(n, f.size1_in(0)) for n in ("u", "w", "s"))
    fx = f(x, p)
    b = ca.jtimes(ca.jtimes(fx, x, u), x, w)
    c = ca.jtimes(b, x, s)
    return _Forms(
        ca.Function("fx", [x, p], [ca.jacobian(fx, x)]),
        ca.Function("B", [x, p, u, w], [b]),
        ca.Function("C", [x, p, u, w, s], [c]),
    )


def _sym(model: Model) -> _Sym:
    if model in _CACHE:
        return _CACHE[model]
    x, pf, xdot, _ = model.symbols
    nx, n = model.nx, model.n_params
    jac = ca.substitute(ca.jacobian(xdot, x), x, ca.DM.zeros(nx))
    jac_v = ca.reshape(ca.jacobian(ca.vec(jac), pf[n]), nx, nx)
    jac0 = ca.Function("jac0", [pf], [jac])
    # augmented Hopf system in z = [v, ω, Re w, Im w]: J w = iω w, cᵀw = 1 (c fixed, complex)
    z = ca.SX.sym("z", 2 * nx + 2)
    pm, cr, ci = ca.SX.sym("pm", n), ca.SX.sym("cr", nx), ca.SX.sym("ci", nx)
    v, om, wr, wi = z[0], z[1], z[2 : 2 + nx], z[2 + nx :]
    jz = jac0(ca.vertcat(pm, v))
    res = ca.vertcat(
        ca.mtimes(jz, wr) + om * wi,
        ca.mtimes(jz, wi) - om * wr,
        ca.dot(cr, wr) - ca.dot(ci, wi) - 1.0,
        ca.dot(ci, wr) + ca.dot(cr, wi),
    )
    newton = ca.Function("hopf_newton", [z, pm, cr, ci], [res, ca.jacobian(res, z)])
    out = _Sym(jac0, ca.Function("jac0_v", [pf], [jac_v]), newton, _forms_of(model.f))
    _CACHE[model] = out
    return out


def _pfull(model: Model, ps: ParamSet | None, speed: float, friction: str) -> np.ndarray:
    if friction not in FRICTION_MODES:
        raise ParameterError("friction", f"must be one of {FRICTION_MODES}, got {friction!r}")
    pv = model.pvec(ps if ps is not None else model.param_set(), float(speed))
    if friction == "excluded":
        for name in model.friction_params:
            pv[model.index(name)] = 0.0
    return pv


# --------------------------------------------------------------------------- eigenvalues
def _jac(model: Model, pv: np.ndarray) -> np.ndarray:
    return np.asarray(_sym(model).jac0(pv))


def eigenvalues(
    model: Model,
    ps: ParamSet | None,
    speeds_ms: Sequence[float] | np.ndarray,
    friction: str = "excluded",
) -> np.ndarray:
    """Eigenvalues (1/s) of the Jacobian at x = 0, shape (n_speeds, nx) complex.

    speeds_ms: speeds (m/s). friction "excluded" zeroes every ``model.friction_params`` entry;
    "included" keeps the (smoothed) friction law. Each row is sorted by decreasing real part.
    """
    speeds = np.atleast_1d(np.asarray(speeds_ms, dtype=float))
    out = np.empty((speeds.size, model.nx), dtype=complex)
    for k, v in enumerate(speeds):
        lam = np.linalg.eigvals(_jac(model, _pfull(model, ps, v, friction)))
        out[k] = lam[np.lexsort((-lam.imag, -lam.real))]
    return out


def spectral_abscissa(
    model: Model,
    ps: ParamSet | None,
    speeds_ms: Sequence[float] | np.ndarray,
    friction: str = "excluded",
) -> np.ndarray:
    """max Re λ (1/s) of the Jacobian at x = 0 per speed, shape (n_speeds,)."""
    return eigenvalues(model, ps, speeds_ms, friction)[:, 0].real


def hopf_margin(
    model: Model, ps: ParamSet | None, speeds_ms: Sequence[float] | np.ndarray
) -> HopfMargin:
    """Largest friction-excluded spectral abscissa over ``speeds_ms`` (m/s) and its speed."""
    speeds = np.atleast_1d(np.asarray(speeds_ms, dtype=float))
    if speeds.size == 0:
        raise ParameterError("speeds_ms", "give at least one speed")
    lead = eigenvalues(model, ps, speeds, "excluded")[:, 0]
    k = int(np.argmax(lead.real))
    v = float(speeds[k])
    return HopfMargin(float(lead[k].real), v, v / KMH, abs(float(lead[k].imag)) / (2 * math.pi))


# --------------------------------------------------------------------------- Lyapunov coefficient
def _multilinear(fun: ca.Function, x0, p, args: Sequence[np.ndarray]) -> np.ndarray:
    """Evaluate a real symmetric multilinear form at complex arguments (real/imag expansion)."""
    out = np.zeros(len(args[0]), dtype=complex)
    parts = [(a.real, a.imag) for a in args]
    for pick in itertools.product((0, 1), repeat=len(args)):
        if any(pick[k] and not np.any(parts[k][1]) for k in range(len(args))):
            continue
        vec = np.asarray(fun(x0, p, *(parts[k][j] for k, j in enumerate(pick)))).ravel()
        out += (1j ** sum(pick)) * vec
    return out


def _eigvecs(a: np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Right and left null vectors of A − iωI (q, p with pᴴ(A − iωI) ≈ 0)."""
    u, _, vh = np.linalg.svd(a - 1j * omega * np.eye(a.shape[0]))
    return vh[-1].conj(), u[:, -1]


def _normalise(q: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q = q / np.linalg.norm(q)
    return q, p / np.conj(np.vdot(p, q))


def _lyapunov(
    forms: _Forms, x0, p, a: np.ndarray, omega: float, q: np.ndarray, padj: np.ndarray
) -> tuple[float, float]:
    """(l1, scale): l1 per Kuznetsov (3.20); scale = sum of the term magnitudes / (2ω)."""
    qb = q.conj()
    b = forms.b
    b_qqb = _multilinear(b, x0, p, [q, qb]).real  # real by symmetry
    h11 = np.linalg.solve(a, b_qqb)
    h20 = np.linalg.solve(2j * omega * np.eye(a.shape[0]) - a, _multilinear(b, x0, p, [q, q]))
    terms = (
        np.vdot(padj, _multilinear(forms.c, x0, p, [q, q, qb])),
        -2.0 * np.vdot(padj, _multilinear(b, x0, p, [q, h11.astype(complex)])),
        np.vdot(padj, _multilinear(b, x0, p, [qb, h20])),
    )
    l1 = sum(t.real for t in terms) / (2.0 * omega)
    return float(l1), float(sum(abs(t) for t in terms) / (2.0 * omega))


def first_lyapunov_coefficient(
    f: ca.Function,
    x0: np.ndarray,
    p: np.ndarray,
    omega: float,
    q: np.ndarray | None = None,
    p_adj: np.ndarray | None = None,
) -> float:
    """First Lyapunov coefficient l1 of ẋ = f(x, p) at a Hopf equilibrium x0 (Kuznetsov 3.20).

    f: any differentiable CasADi Function (x, p) -> ẋ (SX or MX). omega > 0: the critical
    frequency (rad/s), A = f_x(x0, p) must have the eigenvalue iω. q, p_adj: right/adjoint
    eigenvectors (optional; computed if omitted); they are renormalised to ⟨q, q⟩ = 1,
    ⟨p, q⟩ = 1. Returns l1 = Re c1 / ω in 1/[x]² (see the module docstring); l1 < 0:
    supercritical. Raises numpy.linalg.LinAlgError if A is singular.
    """
    if not (math.isfinite(omega) and omega > 0):
        raise ParameterError("omega", f"must be finite and > 0 rad/s, got {omega}")
    forms = _forms_of(f)
    x0 = np.asarray(x0, dtype=float)
    p = np.asarray(p, dtype=float)
    a = np.asarray(forms.jac(x0, p))
    q0, pa0 = _eigvecs(a, omega)
    q = q0 if q is None else np.asarray(q, dtype=complex)
    pa = pa0 if p_adj is None else np.asarray(p_adj, dtype=complex)
    return _lyapunov(forms, x0, p, a, omega, *_normalise(q, pa))[0]


# --------------------------------------------------------------------------- Hopf points
def _scan(model, ps, speeds, friction):
    """Sign changes of Re λ along matched complex pairs: [(k, λ_k, λ_k+1)]."""
    lams = [np.linalg.eigvals(_jac(model, _pfull(model, ps, v, friction))) for v in speeds]
    found = []
    for k in range(len(speeds) - 1):
        a, b = lams[k], lams[k + 1]
        rows, cols = linear_sum_assignment(np.abs(a[:, None] - b[None, :]))
        for i, j in zip(rows, cols):
            la, lb = a[i], b[j]
            if la.imag > 0 and lb.imag > 0 and (la.real <= 0 < lb.real or lb.real <= 0 < la.real):
                found.append((k, la, lb))
    return found


def _newton(sym: _Sym, pm, v0, om0, w0, tol, max_iter):
    """Newton on the augmented system; returns (z, iterations, error message or '')."""
    c = np.conj(w0) / np.vdot(w0, w0)
    z = np.concatenate([[v0, om0], w0.real, w0.imag])
    for it in range(1, max_iter + 1):
        r, jz = (np.asarray(m) for m in sym.newton(z, pm, c.real, c.imag))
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

    A grid of ``n_grid`` speeds is scanned for sign changes of Re λ along complex pairs (matched
    between neighbouring speeds); each is refined by Newton on J(v) w = iω w, cᵀw = 1 (real form,
    unknowns v, ω, Re w, Im w; exact CasADi derivatives incl. dJ/dv) to relative ``tol``. Two
    crossings of one pair within one grid cell are not seen. kind is "degenerate" when
    |l1| <= degenerate_rtol · (sum of the magnitudes of the terms of Kuznetsov's formula).
    With friction "included" the friction law's |θ̇| kink sits at x = 0: l1 then uses CasADi's
    derivative convention (d|u|/du = 0 at 0) and misses the non-smooth quadratic term.
    """
    if not (0.0 <= v_min_ms < v_max_ms and math.isfinite(v_max_ms)):
        raise ParameterError("speed", f"need 0 <= v_min < v_max, got {v_min_ms}, {v_max_ms}")
    if n_grid < 2:
        raise ParameterError("n_grid", f"must be >= 2, got {n_grid}")
    speeds = np.linspace(v_min_ms, v_max_ms, int(n_grid))
    h = speeds[1] - speeds[0]
    pm = _pfull(model, ps, v_min_ms, friction)[:-1]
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
    lam, vec = np.linalg.eig(_jac(model, np.append(pm, v_est)))
    j = int(np.argmin(np.abs(lam - 1j * om_est)))
    z, it, err = _newton(_sym(model), pm, v_est, lam[j].imag, vec[:, j], tol, max_iter)
    v, om = float(z[0]), float(z[1])
    if not err and not bracket[0] <= v <= bracket[1]:
        err = f"Newton left the grid bracket (v = {v:.6g} m/s)"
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
    sym = _sym(model)
    pv = np.append(pm, hp.speed)
    a = _jac(model, pv)
    q, padj = _normalise(hp.eigenvector, _eigvecs(a, hp.omega)[1])
    hp.eigenvector, hp.adjoint = q, padj
    hp.dre_dv = float(np.vdot(padj, np.asarray(sym.jac0_v(pv)) @ q).real)
    if hp.dre_dv != 0:
        hp.direction = "stability_lost" if hp.dre_dv > 0 else "stability_regained"
    lam = np.linalg.eigvals(a)
    rest = np.delete(lam, np.argsort(np.abs(lam - 1j * hp.omega) * np.abs(lam + 1j * hp.omega))[:2])
    hp.other_unstable = int(np.sum(rest.real > 1e-9 * (1.0 + np.abs(rest))))
    try:
        l1, scale = _lyapunov(sym.forms, np.zeros(model.nx), pv, a, hp.omega, q, padj)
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
