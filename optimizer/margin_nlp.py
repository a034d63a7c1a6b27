"""Hopf-margin problems in CasADi with exact derivatives, solved by IPOPT.

Why IPOPT here: the friction-excluded margin is a smooth function of the design only through the
eigen-pairs of J(d, v); written as equality constraints J(d, v_k) w_k = (σ_k + iω_k) w_k (real
pairs, normalised) the problem is a smooth NLP of moderate size (a few thousand variables) with
exact first and second derivatives from CasADi — the setting IPOPT is built for. The spectral
abscissa itself is non-smooth (modes cross), which is why it is not optimised directly.

Two problems share one formulation (u: design normalised to the box, u0: nominal, c: cost per
unit of u, p, n >= 0 with u − u0 = p − n so that Σ c (p + n) is the weighted L1 change):

* ``maximise``: max t − reg·Σ c (p + n)  s.t.  σ_k <= −t for every tracked mode;
* ``closest``:  min Σ c (p + n)           s.t.  σ_k <= −ε for every tracked mode.

Eigen-pair equations are satisfied by *any* eigen-pair, so a tracked mode can be overtaken by
an untracked one. An outer loop therefore checks every design IPOPT returns with numpy on a fine
speed grid and adds the violating (speed, mode) pairs, warm-started, until none is left.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from dynamics.linear import eigenpair_residual
from dynamics.units import KMH

from .linear_design import EigenPair, LinearDesign, design_jacobian
from .space import DesignSpace

__all__ = ["MarginSolution", "solve_margin", "margin_required_speeds"]

#: Modes within this band (1/s) of the least damped one at a speed are tracked from the start.
TRACK_BAND = 1.0
#: Tolerance (1/s) of the numpy check against the tracked maximum.
CHECK_TOL = 1e-6
#: Solvers are built for a multiple of this many pairs; the unused slots repeat the last pair
#: with their margin row unbounded, so the outer loop's growing pair sets (38, 39, 40, ...)
#: reuse one solver instead of building one per size (each build costs about 0.3 s).
PAIR_BLOCK = 8
#: Solvers kept per process (least recently used dropped). The linearisation's base parameter
#: vector (adhesion, friction treatment, vehicle) is an NLP parameter, so one solver serves
#: every μ and request with the same model, design space, size and mode.
SOLVER_CACHE_SIZE = 16

_SOLVERS: OrderedDict[tuple, tuple[ca.Function, threading.Lock]] = OrderedDict()
_SOLVERS_LOCK = threading.Lock()
#: The "closest" problem asks for σ <= −(ε + TIGHTEN) so that the returned design meets ε
#: despite IPOPT's constraint tolerance.
TIGHTEN = 1e-8


@dataclass
class MarginSolution:
    """Result of :func:`solve_margin`.

    design (m,) SI; margin: achieved margin (1/s) by the numpy check on the check grid;
    worst_speed_kmh, worst_frequency_hz: where the least damped shimmy mode sits. success: IPOPT
    converged and the check found no untracked mode above the tracked ones. status: IPOPT return
    status of the last solve; iterations: IPOPT iterations summed over outer loops.
    """

    mode: str
    design: np.ndarray
    margin: float
    worst_speed_kmh: float
    worst_frequency_hz: float
    success: bool
    status: str
    iterations: int
    outer_iterations: int
    tracked_modes: int
    wall_seconds: float
    message: str
    pairs: list[EigenPair] = field(default_factory=list, repr=False)


def _snap(u: np.ndarray, lo: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    """Clip u to [lo, 1] and snap values within tol of a bound onto it (IPOPT stays interior)."""
    u = np.clip(u, lo, 1.0)
    u = np.where(u - lo < tol, lo, u)
    return np.where(1.0 - u < tol, 1.0, u)


def _initial_pairs(lin: LinearDesign, d: np.ndarray, speeds: np.ndarray) -> list[EigenPair]:
    out: list[EigenPair] = []
    for v in speeds:
        out.extend(lin.shimmy_modes(d, float(v), band=TRACK_BAND, limit=3))
    return out


def _build(lin: LinearDesign, space: DesignSpace, n_pairs: int, mode: str, reg: float) -> dict:
    """NLP dict for n_pairs tracked pairs. The parameters p are, per pair, its speed and the
    real and imaginary part of its normalisation c ((2 nx + 1) values, :func:`_params`), then
    the linearisation's base parameter vector (np_full,), so one solver serves every set of
    pairs of that size and every base (:func:`_solver`)."""
    m, nx = space.dim, lin.nx
    model = lin.model
    base = ca.SX.sym("base", model.np_full)
    dsym, vsym, J_sym = design_jacobian(model, space.names, [base[i] for i in range(base.numel())])
    u = ca.SX.sym("u", m)
    pn = ca.SX.sym("pn", 2 * m)
    t = ca.SX.sym("t")
    zs = [ca.SX.sym(f"z{k}", 2 * nx + 2) for k in range(n_pairs)]
    qs = [ca.SX.sym(f"q{k}", 2 * nx + 1) for k in range(n_pairs)]
    d = ca.DM(space.lo) + u * ca.DM(space.width)
    cost = ca.DM(space.scaled_cost)
    dist = ca.dot(cost, pn[:m] + pn[m:])
    g = [u - ca.DM(space.scaled_nominal) - pn[:m] + pn[m:]]
    for z, q in zip(zs, qs):
        Jk = ca.substitute(J_sym, ca.vertcat(dsym, vsym), ca.vertcat(d, q[0]))
        g.append(eigenpair_residual(Jk, z, q[1 : 1 + nx], q[1 + nx :]))
        g.append(z[2 * nx] + t if mode == "maximise" else z[2 * nx])
    x = ca.vertcat(u, pn, t, *zs)
    f = -t + reg * dist if mode == "maximise" else dist
    return {"x": x, "f": f, "g": ca.vertcat(*g), "p": ca.vertcat(*qs, base)}


def _params(pairs: list[EigenPair], base: np.ndarray) -> np.ndarray:
    """The NLP parameters: [speed, Re c, Im c] per tracked pair (c = w/|w|²), then the base
    parameter vector (np_full,) of the linearisation."""
    out = []
    for pr in pairs:
        c = np.conj(pr.w) / np.vdot(pr.w, pr.w)
        out.append(np.concatenate([[pr.speed], c.real, c.imag]))
    out.append(np.asarray(base, dtype=float))
    return np.concatenate(out)


def _g_bounds(space: DesignSpace, nx: int, n_pairs: int, mode: str, eps: float, n_used: int):
    """Constraint bounds: the L1 split, the eigen-pair equations, the margin constraints
    (unbounded for the padding slots k >= n_used)."""
    lbg, ubg = [0.0] * space.dim, [0.0] * space.dim
    for k in range(n_pairs):
        top = 0.0 if mode == "maximise" else -eps - TIGHTEN
        lbg += [0.0] * (2 * nx + 2) + [-ca.inf]
        ubg += [0.0] * (2 * nx + 2) + [top if k < n_used else ca.inf]
    return np.array(lbg), np.array(ubg)


def _padded(pairs: list[EigenPair]) -> list[EigenPair]:
    """pairs padded with copies of the last one to a multiple of :data:`PAIR_BLOCK`."""
    n = -(-len(pairs) // PAIR_BLOCK) * PAIR_BLOCK
    return pairs + [pairs[-1]] * (n - len(pairs)) if pairs else pairs


def _space_key(space: DesignSpace) -> tuple:
    """What of a design space the NLP bakes in: names, box, costs and nominal."""
    arrays = (space.lo, space.width, space.scaled_cost, space.scaled_nominal)
    return (tuple(space.names), *(np.asarray(a, dtype=float).tobytes() for a in arrays))


def _solver(
    lin: LinearDesign, space: DesignSpace, n_pairs: int, mode: str, reg: float, opts
) -> tuple[ca.Function, threading.Lock]:
    """The IPOPT solver for n_pairs pairs and its lock, built once per process for a model,
    design space, size and mode (:data:`SOLVER_CACHE_SIZE`): building it (CasADi's exact
    Hessian of the Lagrangian, about 0.35 s for 40 pairs) costs more than a solve. Calls hold
    the lock, so that ``stats()`` belongs to the caller's solve."""
    key = (
        lin.model.name,
        id(lin.model),
        _space_key(space),
        n_pairs,
        mode,
        reg,
        tuple(sorted(opts.items())),
    )
    with _SOLVERS_LOCK:
        hit = _SOLVERS.get(key)
        if hit is not None:
            _SOLVERS.move_to_end(key)
            return hit
    solver = ca.nlpsol("margin", "ipopt", _build(lin, space, n_pairs, mode, reg), opts)
    with _SOLVERS_LOCK:
        hit = _SOLVERS.setdefault(key, (solver, threading.Lock()))
        while len(_SOLVERS) > SOLVER_CACHE_SIZE:
            _SOLVERS.popitem(last=False)
    return hit


def _bounds(lin: LinearDesign, space: DesignSpace, n_pairs: int, mode: str):
    m, nx = space.dim, lin.nx
    lbx = [*space.scaled_floor, *([0.0] * 2 * m), -50.0 if mode == "maximise" else 0.0]
    ubx = [*([1.0] * m), *([ca.inf] * 2 * m), 50.0 if mode == "maximise" else 0.0]
    per_lb = [-ca.inf] * (2 * nx) + [-ca.inf, 0.05]
    per_ub = [ca.inf] * (2 * nx + 2)
    return np.array(lbx + per_lb * n_pairs, float), np.array(ubx + per_ub * n_pairs, float)


def _x0(space: DesignSpace, u: np.ndarray, pairs: list[EigenPair], mode: str) -> np.ndarray:
    du = u - space.scaled_nominal
    t = -max((p.sigma for p in pairs), default=0.0) if mode == "maximise" else 0.0
    zs = [np.concatenate([p.w.real, p.w.imag, [p.sigma, p.omega]]) for p in pairs]
    return np.concatenate([u, np.maximum(du, 0), np.maximum(-du, 0), [t], *zs])


def solve_margin(
    lin: LinearDesign,
    space: DesignSpace,
    mode: str,
    nlp_speeds_ms: np.ndarray,
    check_speeds_ms: np.ndarray,
    start: np.ndarray,
    eps: float = 0.0,
    reg: float = 1e-3,
    max_outer: int = 6,
    max_iter: int = 300,
) -> MarginSolution:
    """Maximise the margin (mode "maximise") or find the closest design with margin >= eps
    (mode "closest", 1/s) over the admissible box; see the module docstring.

    nlp_speeds_ms: speeds (m/s) whose modes start tracked; check_speeds_ms: finer grid of the
    numpy check (m/s). start: initial design (m,) SI (admissible). Failures are reported in the
    result (``success``/``message``), never raised.
    """
    t0 = time.perf_counter()
    u = np.clip(space.to_scaled(start), space.scaled_floor, 1.0)
    pairs = _initial_pairs(lin, space.from_scaled(u), np.asarray(nlp_speeds_ms, float))
    opts = {
        "ipopt.print_level": 0,
        "print_time": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": 1e-9,
        "ipopt.acceptable_tol": 1e-6,
        "ipopt.constr_viol_tol": 1e-10,
    }
    iters, status, ok, msg = 0, "not run", False, ""
    outer = 0
    for outer in range(1, max_outer + 1):
        slots = _padded(pairs)
        solver, lock = _solver(lin, space, len(slots), mode, reg, opts)
        lbg, ubg = _g_bounds(space, lin.nx, len(slots), mode, eps, len(pairs))
        lbx, ubx = _bounds(lin, space, len(slots), mode)
        x0 = np.clip(_x0(space, u, slots, mode), lbx, ubx)
        with lock:
            sol = solver(x0=x0, p=_params(slots, lin.base), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            st = solver.stats()
        iters += int(st.get("iter_count", 0))
        status = str(st.get("return_status", "unknown"))
        xs = np.asarray(sol["x"]).ravel()
        u = _snap(xs[: space.dim], space.scaled_floor)
        nx = lin.nx
        base = 3 * space.dim + 1
        new_pairs = []
        for k, pr in enumerate(pairs):
            z = xs[base + k * (2 * nx + 2) : base + (k + 1) * (2 * nx + 2)]
            new_pairs.append(
                EigenPair(
                    pr.speed, float(z[2 * nx]), float(z[2 * nx + 1]), z[:nx] + 1j * z[nx : 2 * nx]
                )
            )
        pairs = new_pairs
        d = space.from_scaled(u)
        # numpy check: any shimmy mode above the tracked maximum (maximise) or above −eps?
        me = lin.margins(d, check_speeds_ms)
        limit = (max(p.sigma for p in pairs) if mode == "maximise" else -eps) + CHECK_TOL
        bad = np.nonzero(me.abscissa[0] > limit)[0]
        ok = bool(st.get("success", False))
        if bad.size == 0:
            msg = f"IPOPT {status}; numpy check on {len(check_speeds_ms)} speeds passed"
            break
        ok = False
        worst = bad[np.argsort(-me.abscissa[0, bad])][:6]
        for k in worst:
            for pr in lin.shimmy_modes(d, float(check_speeds_ms[k]), band=0.0, limit=1):
                pairs.append(pr)
        msg = (
            f"IPOPT {status}; {bad.size} check speeds above the tracked modes after "
            f"{outer} outer iterations"
        )
    d = space.from_scaled(u)
    me = lin.margins(d, check_speeds_ms)
    return MarginSolution(
        mode=mode,
        design=d,
        margin=float(me.margin[0]),
        worst_speed_kmh=float(me.worst_speed_kmh[0]),
        worst_frequency_hz=float(me.worst_frequency_hz[0]),
        success=ok,
        status=status,
        iterations=iters,
        outer_iterations=outer,
        tracked_modes=len(pairs),
        wall_seconds=time.perf_counter() - t0,
        message=msg,
        pairs=pairs,
    )


def margin_required_speeds(
    lo_kmh: float, hi_kmh: float, extend_kmh: float, step_kmh: float, floor_kmh: float = 1.0
) -> np.ndarray:
    """Speed grid (m/s) of the margin requirement: [lo − Δv, hi + Δv] (lo clipped at floor)."""
    a = max(floor_kmh, lo_kmh - extend_kmh)
    b = hi_kmh + extend_kmh
    n = max(2, int(math.ceil((b - a) / step_kmh - 1e-9)) + 1)
    return np.linspace(a, b, n) * KMH
