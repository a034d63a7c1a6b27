"""Robust design search: the design closest to nominal whose distance to the critical manifold
is at least √n in the scaled uncertain space (normal-vector method).

Stages and solvers (why):

1. Seek (continuation): stability reports at the box centre, its corners, then further out
   (SEEK_RADII times the box, corners and axes) until one shows
   folds of cycles; their fold curve in the first uncertain parameter gives tips
   (found during its run, :mod:`dynamics.continuation.tips`) and edge folds, the starts on the
   manifold.
2. Distance l(d) (IPOPT through CasADi, :mod:`.normal_vector`): the closest critical point of a
   design, warm-started from the closest point of the nearest design already evaluated, carried
   to the new design by Newton projections in steps of at most MAX_DU (a continuation in d); a
   tip that reaches a speed edge hands over to the edge-fold system.
3. Design (SLSQP, ``scipy.optimize``): min Σ c_i |u_i − u0_i| (the weighted relative change from
   nominal that the per-μ recommendation minimises, in the scaled box u) subject to
   l(u) ≥ √n + DISTANCE_BUFFER, the L1 cost split into non-negative parts; l's gradient is the
   manifold's first-order shift (exact up to the directional differences of the test
   functions). SLSQP because the problem has 2·dim variables and one expensive smooth
   constraint. If no design reaches √n, the largest
   distance in the box is found the same way and the design variables that bound it (at a box
   limit with dl/du pointing outward) are reported.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from dynamics.continuation import fold_curves, stability_report
from dynamics.continuation.settings import DEFAULT, ContinuationSettings
from dynamics.continuation.special import EDGE, ESTIMATED, REFINED, TIP, SpecialPoint
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.units import KMH

from .normal_vector import design_gradient, project, solve_closest
from .space import DesignSpace
from .uncertainty import UncertainBox

__all__ = ["DistanceEval", "RobustSearch", "DISTANCE_BUFFER", "MAX_DU"]

#: The design search asks for l >= √n + this (scaled units), so that the returned design meets
#: √n despite the solvers' tolerances.
DISTANCE_BUFFER = 0.01
#: Largest tracking step (∞-norm in the normalised design box) when the closest point of one
#: design is carried to another.
MAX_DU = 0.05
#: Smallest tracking step (normalised design units) before tracking gives up.
MIN_DU = 0.005
#: Extension of the seek's fold-curve parameter range beyond the box (half-widths).
SEEK_EXTEND = 5.0
#: Radii (multiples of the box) of the seek's further probes when the box shows no folds.
SEEK_RADII = (2.0, 3.0)
#: SLSQP iterations.
SLSQP_MAX_ITER = 30
#: A speed within this (m/s) of an edge is at the edge.
EDGE_TOL = 1e-6


@dataclass
class DistanceEval:
    """l at one design: u (m,) normalised, d (m,) SI, the closest point (None: none found),
    the signed distance (−inf where none was found), its gradient dl/du (m,) or None."""

    u: np.ndarray
    d: np.ndarray
    closest: SpecialPoint | None
    distance: float
    grad_u: np.ndarray | None
    message: str = ""
    candidates: list[SpecialPoint] = field(default_factory=list)


def _start(
    kind: str,
    x0: np.ndarray,
    period_s: float,
    speed: float,
    alpha: np.ndarray,
    scale: np.ndarray,
    status: str = REFINED,
) -> SpecialPoint:
    """A start on the critical manifold: kind "tip"/"edge", fold cycle (x0 (nx,), period s,
    speed m/s), alpha (n,) SI, state scales (nx,); status "estimated" for a predicted one."""
    return SpecialPoint(kind, status, speed, period_s, x0, alpha=alpha, scale=scale)


class RobustSearch:
    """State of one robust design search (see the module docstring). speeds_kmh: operating
    range; progress(message) is told about each stage."""

    def __init__(
        self,
        model: Model,
        ps: ParamSet,
        box: UncertainBox,
        space: DesignSpace,
        speeds_kmh: tuple[float, float],
        settings: ContinuationSettings = DEFAULT,
        tick: Callable[[], None] | None = None,
    ) -> None:
        self.model, self.ps, self.box, self.space = model, ps, box, space
        self.speeds = (speeds_kmh[0] * KMH, speeds_kmh[1] * KMH)
        self.settings = settings
        self.tick = tick or (lambda: None)
        self.evals: list[DistanceEval] = []
        self.notes: list[str] = []
        self.seeks = 0
        self.nlp_solves = 0
        self.nlp_iterations = 0

    # ------------------------------------------------------------------ seek
    def _ps(self, d: np.ndarray) -> ParamSet:
        return self.space.apply(self.ps, d)

    def seek(self, d: np.ndarray) -> list[SpecialPoint]:
        """Starts on the manifold of design d (with their state scales): tips and edge folds
        of the fold curves in the first uncertain parameter, from the first of the probes
        that shows folds."""
        self.seeks += 1
        box, (v_lo, v_hi) = self.box, self.speeds
        p0 = box.params[0]
        specs = {s.name: s for s in self.model.params}
        q_lo = max(max(specs[n].lo for n in p0.names), p0.centre - SEEK_EXTEND * p0.half)
        q_hi = min(min(specs[n].hi for n in p0.names), p0.centre + SEEK_EXTEND * p0.half)
        for a in self.probes():
            ps_p = box.apply(self._ps(d), a)
            rep = stability_report(self.model, ps_p, v_lo, v_hi, settings=self.settings)
            self.tick()
            if not rep.folds_kmh:
                continue
            curves = fold_curves(
                self.model,
                ps_p,
                p0.group,
                v_lo,
                v_hi,
                settings=self.settings,
                report=rep,
                q_min=q_lo,
                q_max=q_hi,
            )
            starts = []
            for c in curves:
                rest = list(a[1:])
                for tp in c.tips:
                    if tp.refined and v_lo <= tp.speed <= v_hi:
                        alpha = np.array([tp.value, *rest])
                        starts.append(_start(TIP, tp.x0, tp.period_s, tp.speed, alpha, c.scale))
                for i in (0, len(c.speed) - 1) if len(c.speed) else ():
                    if min(abs(c.speed[i] - v_lo), abs(c.speed[i] - v_hi)) < EDGE_TOL:
                        alpha = np.array([c.value[i], *rest])
                        starts.append(
                            _start(EDGE, c.states[i], c.period_s[i], c.speed[i], alpha, c.scale)
                        )
            self.tick()
            if starts:
                return starts
        return []

    def probes(self) -> list[np.ndarray]:
        """Where the seek looks for folds (SI, in order): the box centre, its corners, then
        the corners and axis points at SEEK_RADII times the box (inside the valid ranges)."""
        box = self.box
        specs = {s.name: s for s in self.model.params}
        lo = np.array([max(specs[n].lo for n in p.names) for p in box.params])
        hi = np.array([min(specs[n].hi for n in p.names) for p in box.params])
        out = [box.centre, *box.corners()]
        signs = box.to_scaled(box.corners())
        axes = np.vstack([np.eye(box.dim), -np.eye(box.dim)]) * math.sqrt(box.dim)
        for r in SEEK_RADII:
            out += [np.clip(box.from_scaled(r * s), lo, hi) for s in np.vstack([signs, axes])]
        return out

    # ------------------------------------------------------------------ distance
    def _solve(self, d: np.ndarray, kind: str, start) -> list[SpecialPoint]:
        """Closest points from one start: its own kind, and the edge fold where a tip ends at
        a speed edge."""
        ps_d = self._ps(d)
        out = []
        cp = solve_closest(
            self.model, ps_d, self.box, kind, start, start.scale, self.speeds, self.settings
        )
        self.nlp_solves += 1
        self.tick()
        if cp is None:
            return out
        self.nlp_iterations += cp.iterations
        out.append(cp)
        if cp.kind == TIP and min(abs(cp.speed - v) for v in self.speeds) < 1e-3:
            v_e = min(self.speeds, key=lambda v: abs(cp.speed - v))
            st = _start(EDGE, cp.x0, cp.period_s, v_e, cp.alpha, cp.scale, ESTIMATED)
            ce = solve_closest(
                self.model, ps_d, self.box, EDGE, st, cp.scale, self.speeds, self.settings
            )
            self.nlp_solves += 1
            if ce is not None:
                out.append(ce)
        return out

    def _track(self, base: DistanceEval, u: np.ndarray) -> SpecialPoint | None:
        """A start on the manifold of design u: base's closest point carried along the segment
        base.u -> u by Newton projections (steps of at most MAX_DU, halved on failure down to
        MIN_DU), α first shifted along the normal by the first-order change of l."""
        cp = base.closest
        st = _start(cp.kind, cp.x0, cp.period_s, cp.speed, cp.alpha, cp.scale)
        du = u - base.u
        gap = float(np.max(np.abs(du)))
        if gap == 0.0:
            return st
        f, step = 0.0, min(1.0, MAX_DU / gap)
        g = base.grad_u if base.grad_u is not None else np.zeros_like(du)
        while f < 1.0:
            f_new = min(1.0, f + step)
            dl = float(g @ du) * (f_new - f)
            pred = _start(
                st.kind,
                st.x0,
                st.period_s,
                st.speed,
                st.alpha + dl * self.box.half * cp.normal_scaled,
                st.scale,
                ESTIMATED,
            )
            d_k = self.space.from_scaled(base.u + f_new * du)
            ps_k = self._ps(d_k)
            res = project(self.model, ps_k, self.box, st.kind, pred, st.scale, self.settings)
            self.tick()
            if res is None:
                step *= 0.5
                if step * gap < MIN_DU:
                    return None
                continue
            st = _start(st.kind, *res, st.scale)
            f = f_new
        return st

    def _nearest(self, u: np.ndarray) -> DistanceEval | None:
        good = [e for e in self.evals if e.closest is not None]
        return min(good, key=lambda e: float(np.max(np.abs(e.u - u)))) if good else None

    def evaluate(self, u: np.ndarray) -> DistanceEval:
        """l and dl/du at the normalised design u (cached; continuation from the nearest
        evaluated design, a fresh seek when none is near or tracking fails)."""
        u = np.clip(np.asarray(u, float), self.space.scaled_floor, 1.0)
        for e in self.evals:
            if np.allclose(e.u, u, rtol=0, atol=1e-12):
                return e
        base = self._nearest(u)
        d = self.space.from_scaled(u)
        cands: list[SpecialPoint] = []
        st = self._track(base, u) if base is not None else None
        if st is not None:
            cands = self._solve(d, st.kind, st)
        if not [c for c in cands if c.critical and c.side_known]:
            for st in self.seek(d):
                cands += self._solve(d, st.kind, st)
        ok = [c for c in cands if c.critical and c.side_known]
        if not ok:
            ev = DistanceEval(u, d, None, -math.inf, None, "no critical point found", cands)
            self.evals.append(ev)
            return ev
        best = min(ok, key=lambda c: abs(c.distance))
        g = design_gradient(
            self.model, self._ps(d), self.box, self.space.names, d, best, self.settings
        )
        gu = None if g is None else g * self.space.width
        ev = DistanceEval(u, d, best, float(best.distance), gu, best.message, cands)
        self.evals.append(ev)
        return ev

    # ------------------------------------------------------------------ design
    def _slsqp(self, u0: np.ndarray, target: float | None) -> np.ndarray:
        """SLSQP from u0: min cost s.t. l >= target, or (target None) max l − 1e-3·cost."""
        sp, m = self.space, self.space.dim
        c = sp.scaled_cost
        un = np.clip(sp.scaled_nominal, sp.scaled_floor, 1.0)

        def u_of(x: np.ndarray) -> np.ndarray:
            return np.clip(un + x[:m] - x[m:], sp.scaled_floor, 1.0)

        def lval(x: np.ndarray) -> float:
            e = self.evaluate(u_of(x))
            return e.distance if math.isfinite(e.distance) else -10.0

        def lgrad(x: np.ndarray) -> np.ndarray:
            e = self.evaluate(u_of(x))
            g = e.grad_u if e.grad_u is not None else np.zeros(m)
            return np.concatenate([g, -g])

        bounds = [(0.0, 1.0 - un[i]) for i in range(m)] + [
            (0.0, un[i] - sp.scaled_floor[i]) for i in range(m)
        ]
        x0 = np.concatenate([np.maximum(u0 - un, 0), np.maximum(un - u0, 0)])
        cost = np.concatenate([c, c])
        if target is None:
            res = minimize(
                lambda x: -lval(x) + 1e-3 * cost @ x,
                x0,
                jac=lambda x: -lgrad(x) + 1e-3 * cost,
                bounds=bounds,
                method="SLSQP",
                options={"maxiter": SLSQP_MAX_ITER, "ftol": 1e-5},
            )
        else:
            res = minimize(
                lambda x: float(cost @ x),
                x0,
                jac=lambda x: cost,
                bounds=bounds,
                constraints=[{"type": "ineq", "fun": lambda x: lval(x) - target, "jac": lgrad}],
                method="SLSQP",
                options={"maxiter": SLSQP_MAX_ITER, "ftol": 1e-6},
            )
        self.notes.append(
            f"SLSQP ({'max distance' if target is None else 'closest'}): {res.message}"
        )
        return u_of(res.x)

    def design(self, required: float) -> tuple[DistanceEval, bool, list[str]]:
        """The design closest to nominal with l >= required (+ buffer). Returns (its
        evaluation, reached, limiting design variables (edge names) if not reached)."""
        sp = self.space
        u_nom = np.clip(sp.scaled_nominal, sp.scaled_floor, 1.0)
        first = self.evaluate(u_nom)
        if first.distance >= required:
            return first, True, []
        target = required + DISTANCE_BUFFER
        u = self._slsqp(u_nom, target)
        ev = self.evaluate(u)
        feas = [e for e in self.evals if e.distance >= required]
        if feas:
            best = min(feas, key=lambda e: float(sp.scaled_cost @ np.abs(e.u - u_nom)))
            return best, True, []
        u = self._slsqp(u, None)
        ev = max(self.evals, key=lambda e: e.distance)
        return ev, ev.distance >= required, self.limiting(ev)

    def limiting(self, ev: DistanceEval) -> list[str]:
        """Design variables at a box limit whose dl/du points out of the box."""
        sp, out = self.space, []
        if ev.grad_u is None:
            return out
        for i, name in enumerate(sp.edge_names):
            at_lo = ev.u[i] <= sp.scaled_floor[i] + 1e-6 and ev.grad_u[i] < 0
            at_hi = ev.u[i] >= 1.0 - 1e-6 and ev.grad_u[i] > 0
            if at_lo or at_hi:
                out.append(name)
        return out
