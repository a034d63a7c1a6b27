"""Detection and refinement of bifurcations of cycles along a branch, and its Hopf end.

Between consecutive branch points: a fold of cycles (LPC) where dv/ds changes sign, refined by
Newton on the minimally augmented system (:class:`.systems.FoldSystem`); period doubling (PD, a
real multiplier through −1) and Neimark–Sacker (NS, a complex pair through the unit circle),
refined by secant steps on the test function along the branch; a change of the number of
unstable multipliers without any of these is reported as a possible branch point (BP).
Refinement that fails leaves an interpolated point (refined False). :func:`hopf_end` is the
zero-amplitude end point of a branch at a Hopf point of straight running.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence

import numpy as np

from ..orbits import ORBIT_CONVERGED
from .pac import PacPoint, correct, solve_point, tangent
from .results import POINT_INTERPOLATED, BranchPoint
from .settings import DEFAULT, ContinuationSettings
from .special import (
    BRANCH_POINT,
    ESTIMATED,
    FOLD,
    HOPF,
    PERIOD_DOUBLING,
    REFINED,
    TORUS,
    SpecialPoint,
)
from .systems import CycleSystem, FoldSystem
from .track import fold_newton

__all__ = ["detect", "hopf_end", "near_hopf", "phi_pd", "phi_ns"]


def phi_pd(mult: np.ndarray, settings: ContinuationSettings = DEFAULT) -> float:
    """PD test function: largest modulus of the real negative multipliers − 1 (or −1)."""
    tol = settings.real_multiplier_tol
    real_neg = mult[(np.abs(mult.imag) <= tol * np.maximum(1.0, np.abs(mult))) & (mult.real < 0)]
    return float(np.max(np.abs(real_neg))) - 1.0 if real_neg.size else -1.0


def phi_ns(mult: np.ndarray, settings: ContinuationSettings = DEFAULT) -> float:
    """NS test function: largest modulus of the complex multipliers − 1 (or −1)."""
    cplx = mult[np.abs(mult.imag) > settings.real_multiplier_tol * np.maximum(1.0, np.abs(mult))]
    return float(np.max(np.abs(cplx))) - 1.0 if cplx.size else -1.0


def _refine_fold(
    cyc: CycleSystem, a: PacPoint, b: PacPoint, omega: np.ndarray, s: ContinuationSettings
) -> PacPoint | None:
    """Newton on the minimally augmented system from the endpoint nearer the fold."""
    iv = cyc.nx + 1
    wa, wb = abs(a.t[iv]), abs(b.t[iv])
    z0 = (wb * a.z + wa * b.z) / (wa + wb) if wa + wb > 0 else a.z
    start = a if wa <= wb else b
    cyc.reanchor(start.z)
    # put the interpolated guess back on the branch (arclength through it)
    z_g, _ = correct(cyc, z0, omega * start.t, float((omega * start.t) @ z0), None, s)
    if z_g is None:
        z_g = start.z.copy()
    cyc.reanchor(z_g)
    fs = FoldSystem.at(cyc, z_g, s)
    if fs is None:
        return None
    z, _ = fold_newton(fs, z_g.copy(), s)
    if z is None:
        return None
    # must lie between the two bracketing points in speed (±small margin)
    lo, hi = sorted([a.z[iv], b.z[iv]])
    if not (lo - s.fold_bracket_margin <= z[iv] <= hi + s.fold_bracket_margin):
        return None
    return solve_point(cyc, z, omega, a.t, lambda z_, M, t: cyc.point(z_, M, t, kind=FOLD))


def _refine_crossing(
    cyc: CycleSystem,
    a: PacPoint,
    b: PacPoint,
    phi: Callable[[np.ndarray], float],
    omega: np.ndarray,
    kind: str,
    s: ContinuationSettings,
) -> PacPoint | None:
    """Secant on phi(multipliers) along the branch between a and b."""
    fa, fb = phi(a.pt.multipliers), phi(b.pt.multipliers)
    za, ta = a.z, a.t
    sa, sb = 0.0, float(np.sum(omega * ta * (b.z - za)))
    best = None
    cyc.reanchor(za)
    for _ in range(s.crossing_max_iter):
        if fb == fa:
            break
        sc = sa - fa * (sb - sa) / (fb - fa)
        z_pred = za + sc * ta
        aa = omega * ta
        z, _ = correct(cyc, z_pred, aa, float(aa @ z_pred), None, s)
        if z is None:
            break
        cyc.reanchor(z)
        out = cyc.jacobian(z)
        cyc.reanchor(za)
        if out is None:
            break
        t = tangent(out[1], omega, ta)
        pt = cyc.point(z, out[2], t, kind=kind)
        best = PacPoint(z, t, out[2], pt)
        f = phi(pt.multipliers)
        if abs(f) < s.crossing_tol:
            break
        if np.sign(f) == np.sign(fa):
            sa, fa = sc, f
        else:
            sb, fb = sc, f
    return best


def _interpolated(cyc: CycleSystem, a: PacPoint, b: PacPoint, f: float, kind: str) -> PacPoint:
    """Point at fraction f of the chord from a to b (refinement failed)."""
    z = a.z + f * (b.z - a.z)
    pa, pb = a.pt, b.pt
    pt = BranchPoint(
        speed=float(z[cyc.nx + 1]),
        period_s=float(z[cyc.nx]),
        x0=cyc.x0(z),
        amplitude=pa.amplitude + f * (pb.amplitude - pa.amplitude),
        half_p2p=pa.half_p2p + f * (pb.half_p2p - pa.half_p2p),
        multipliers=pa.multipliers,
        trivial_multiplier=pa.trivial_multiplier,
        floquet_max_abs=pa.floquet_max_abs + f * (pb.floquet_max_abs - pa.floquet_max_abs),
        stable=pa.stable,
        n_unstable=pa.n_unstable,
        converged=False,
        status=POINT_INTERPOLATED,
        message="interpolated between two branch points",
        iterations=0,
        n_steps=pa.n_steps,
        output_names=pa.output_names,
        dv_ds=0.0,
        kind=kind,
    )
    return PacPoint(z, a.t, a.M, pt)


def detect(
    cyc: CycleSystem,
    raws: list[PacPoint],
    omega: np.ndarray,
    settings: ContinuationSettings = DEFAULT,
) -> tuple[list[PacPoint], list[SpecialPoint]]:
    """Insert special points (refined if ``settings.refine``) between consecutive points;
    returns (points, specials)."""
    s = settings
    refine = s.refine
    iv = cyc.nx + 1
    out: list[PacPoint] = [raws[0]]
    tests = ((PERIOD_DOUBLING, lambda mu: phi_pd(mu, s)), (TORUS, lambda mu: phi_ns(mu, s)))
    for a, b in zip(raws[:-1], raws[1:]):
        found: list[tuple[PacPoint, str, bool, str]] = []
        if a.pt.kind == HOPF or b.pt.kind == HOPF:
            out.append(b)
            continue
        lpc = np.sign(a.t[iv]) != np.sign(b.t[iv]) and a.t[iv] != 0
        if lpc:
            r = _refine_fold(cyc, a, b, omega, s) if refine else None
            if r is None:
                f = a.t[iv] / (a.t[iv] - b.t[iv])
                found.append((_interpolated(cyc, a, b, f, FOLD), FOLD, False, "interpolated"))
            else:
                found.append((r, FOLD, True, ""))
        for kind, phi in tests:
            fa, fb = phi(a.pt.multipliers), phi(b.pt.multipliers)
            if fa * fb < 0:
                r = _refine_crossing(cyc, a, b, phi, omega, kind, s) if refine else None
                if r is None:
                    f = fa / (fa - fb)
                    found.append((_interpolated(cyc, a, b, f, kind), kind, False, "interpolated"))
                else:
                    found.append((r, kind, True, ""))
        if a.pt.n_unstable != b.pt.n_unstable and not found:
            found.append(
                (
                    _interpolated(cyc, a, b, 0.5, BRANCH_POINT),
                    BRANCH_POINT,
                    False,
                    "real multiplier crossed +1 without a fold (branch point?)",
                )
            )
        sa = [float(np.sum(omega * a.t * (r.z - a.z))) for r, *_ in found]
        for k in np.argsort(sa):
            r, kind, refined, msg = found[k]
            r.pt.kind, r.refined, r.msg = kind, refined, msg
            out.append(r)
        out.append(b)
    specials = [_special(r, i) for i, r in enumerate(out) if r.pt.kind]
    return out, specials


def _special(r: PacPoint, index: int) -> SpecialPoint:
    """The special point of an inserted branch point (its cycle copied)."""
    pt = copy.deepcopy(r.pt)
    return SpecialPoint(
        pt.kind,
        REFINED if r.refined else ESTIMATED,
        pt.speed,
        pt.period_s,
        pt.x0,
        r.msg,
        amplitude=pt.amplitude,
        cycle=pt,
        index=index,
    )


def hopf_end(cyc: CycleSystem, speed: float, omega_h: float, like: PacPoint) -> PacPoint:
    """End point of a branch at a Hopf point of x = 0 (speed m/s, ω rad/s): zero amplitude,
    multipliers exp(λT) of the non-critical eigenvalues; z, t and M follow ``like``."""
    p = cyc.base.copy()
    p[-1] = speed
    if cyc.q_idx:
        p[cyc.q_idx] = like.z[cyc.nx + 2]
    lam = np.linalg.eigvals(np.asarray(cyc.model.jac_x(np.zeros(cyc.nx), p)))
    T = 2 * math.pi / omega_h
    crit = np.argsort(np.abs(lam.real) + np.abs(np.abs(lam.imag) - omega_h))[:2]
    mult = np.exp(np.delete(lam, crit) * T)
    mult = mult[np.argsort(-np.abs(mult))]
    n_uns = int(np.sum(np.abs(mult) > 1.0))
    z = like.z.copy()
    z[: cyc.nx] = 0.0
    z[cyc.nx], z[cyc.nx + 1] = T, speed
    ny = like.pt.amplitude.shape[0]
    pt = BranchPoint(
        speed=float(speed),
        period_s=float(T),
        x0=np.zeros(cyc.nx),
        amplitude=np.zeros(ny),
        half_p2p=np.zeros(ny),
        multipliers=mult,
        trivial_multiplier=1.0 + 0j,
        floquet_max_abs=float(np.abs(mult[0])) if mult.size else 0.0,
        stable=n_uns == 0,
        n_unstable=n_uns,
        converged=True,
        status=ORBIT_CONVERGED,
        message="zero-amplitude cycle at a Hopf point of straight running",
        iterations=0,
        output_names=tuple(cyc.model.output_names),
        dv_ds=0.0,
        kind=HOPF,
    )
    return PacPoint(z, like.t, like.M, pt, True, "branch ends at a Hopf point of straight running")


def near_hopf(
    hopf: Sequence[tuple[float, float]], v: float, tol: float
) -> tuple[float, float] | None:
    """The Hopf point (speed m/s, ω rad/s) nearest to v if within tol (m/s), else None."""
    best = min(hopf, key=lambda h: abs(h[0] - v), default=None)
    return best if best is not None and abs(best[0] - v) <= tol else None
