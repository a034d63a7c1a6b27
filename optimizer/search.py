"""Search of one adhesion case: linear stage, sampling, refinement, certification.

Stages and the solver of each (why):

1. Linear (IPOPT, :mod:`.margin_nlp`): the largest friction-excluded margin in the box, the
   closest design meeting the required margin, and a short path of closest designs at
   intermediate margins — smooth NLPs with exact CasADi derivatives.
2. Sampling (compiled ensemble simulator): scrambled Sobol designs (``scipy.stats.qmc``, fixed
   seed) plus the nominal, one-variable changes to the box ends and the IPOPT designs, all in
   one ensemble of designs × speeds × excitations. The shimmy objectives (amplitude,
   coexistence) are non-smooth in the design (a cycle is born at a fold with finite amplitude),
   so they are sampled, not differentiated.
3. Refinement: a convex surrogate fitted with cvxpy proposes a direction (:mod:`.surrogate`);
   batched bisection along segments from the nominal design to feasible designs finds the
   feasibility boundary; coordinate polishing moves each variable back toward nominal as far as
   the goals allow. Every step is a full-model evaluation.
4. Certification (:mod:`.certify`) at the sweep protocol's fidelity.

Designs whose friction-excluded margin fails a hard margin requirement are screened out with the
(cheap) eigenvalue check before any simulation.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from dynamics.linear import MARGIN_TOL
from dynamics.model import Model
from dynamics.params import ParamSet
from dynamics.units import KMH, fmt_intervals

from .evaluate import Evaluator, Fidelity, NonlinearMetrics, speed_grid
from .linear_design import LinearDesign
from .margin_nlp import MarginSolution, margin_required_speeds, solve_margin
from .options import RecommendOptions
from .result import SolverRun, StabilitySummary
from .space import DesignSpace
from .surrogate import closest_in_sublevel, fit_convex_surrogate
from .verify import stability_summary

__all__ = ["Candidate", "CaseSearch"]


@dataclass
class Candidate:
    """One evaluated design (SI, (m,)): stage, margin (1/s), distance from nominal and the
    full-model metrics (None if screened out before simulation)."""

    d: np.ndarray
    stage: str
    margin: float
    distance: float
    fidelity: str | None = None
    metrics: NonlinearMetrics | None = None
    speeds: str = "grid"


class CaseSearch:
    """State of the search for one adhesion case (ps carries the case's adhesion)."""

    def __init__(
        self,
        model: Model,
        ps: ParamSet,
        space: DesignSpace,
        opts: RecommendOptions,
        speeds_kmh: tuple[float, float],
        seed: int,
        on_cases: Callable[[int], None] | None = None,
    ) -> None:
        self.model, self.ps, self.space, self.opts = model, ps, space, opts
        self.lo, self.hi = speeds_kmh
        self.seed = seed
        self.lin = LinearDesign(model, ps, space)
        self.ev = Evaluator(model, ps, space, opts.amplitude_limit_deg, opts.nthreads, on_cases)
        ext = opts.margin_extend_kmh
        self.check_v = margin_required_speeds(self.lo, self.hi, ext, opts.margin_check_step_kmh)
        self.nlp_v = margin_required_speeds(self.lo, self.hi, ext, opts.margin_nlp_step_kmh)
        self.eps = opts.margin_required
        pr = list(opts.priorities)
        self.hard = pr[: pr.index("closeness")]
        self.active: list[str] = list(self.hard)
        self.cands: list[Candidate] = []
        self.solvers: list[SolverRun] = []
        self.notes: list[str] = []
        self._cache: dict[tuple, Candidate] = {}
        self.margin_max: MarginSolution | None = None
        self.margin_closest: MarginSolution | None = None
        self.margin_reachable = False
        self.shimmy_attainable = False

    # ------------------------------------------------------------------ basics
    @property
    def u_start(self) -> np.ndarray:
        """Nominal design projected onto the admissible box, in u."""
        return self.space.to_scaled(self.space.clip(self.space.nominal))

    def grid(self, fid: Fidelity) -> np.ndarray:
        return speed_grid(self.lo, self.hi, fid.speed_step_kmh)

    def margin_ok(self, margin: float) -> bool:
        return margin >= self.eps - MARGIN_TOL

    def hard_margin(self) -> bool:
        return "margin" in self.active

    def feasible(self, c: Candidate) -> bool:
        """Meets every active hard goal (simulated designs only)."""
        if c.metrics is None:
            return False
        if "shimmy" in self.active and not c.metrics.shimmy_ok:
            return False
        return not (self.hard_margin() and not self.margin_ok(c.margin))

    def run(
        self,
        designs: np.ndarray,
        stages: list[str] | str,
        fid: Fidelity,
        speeds: np.ndarray | None = None,
        screen: bool = True,
    ) -> list[Candidate]:
        """Evaluate designs (n, m) SI in one ensemble (cached per design, fidelity and grid).

        screen: skip the simulation of designs that fail a hard margin requirement."""
        designs = np.atleast_2d(np.asarray(designs, dtype=float))
        n = designs.shape[0]
        stages = [stages] * n if isinstance(stages, str) else list(stages)
        grid = self.grid(fid) if speeds is None else np.asarray(speeds, float)
        tag = "grid" if speeds is None else "focus"
        margins = self.lin.margins(designs, self.check_v).margin
        dist = self.space.distance(designs)
        out: list[Candidate | None] = [None] * n
        todo: list[int] = []
        keys = []
        for i in range(n):
            key = (fid.name, tag, tuple(np.round(grid, 9)), tuple(np.round(designs[i], 12)))
            keys.append(key)
            if key in self._cache:
                out[i] = self._cache[key]
            elif screen and self.hard_margin() and not self.margin_ok(margins[i]):
                c = Candidate(designs[i].copy(), stages[i], float(margins[i]), float(dist[i]))
                self.cands.append(c)
                out[i] = c
            else:
                todo.append(i)
        # drop duplicates inside the batch
        uniq: dict[tuple, int] = {}
        for i in todo:
            uniq.setdefault(keys[i], i)
        first = list(uniq.values())
        mets = self.ev.evaluate(designs[first], grid, fid) if first else []
        for i, met in zip(first, mets):
            c = Candidate(
                designs[i].copy(), stages[i], float(margins[i]), float(dist[i]), fid.name, met, tag
            )
            self.cands.append(c)
            self._cache[keys[i]] = c
        for i in todo:
            out[i] = self._cache[keys[i]]
        return out  # type: ignore[return-value]

    # ------------------------------------------------------------------ 1. linear
    def linear_stage(self) -> list[tuple[np.ndarray, str]]:
        """IPOPT margin problems; returns designs (SI) with stage labels for the sampling."""
        sp = self.space
        start = sp.clip(sp.nominal)
        mm = solve_margin(self.lin, sp, "maximise", self.nlp_v, self.check_v, start)
        self.margin_max = mm
        self._record("ipopt", "maximise the friction-excluded margin over the box", mm)
        self.margin_reachable = self.margin_ok(mm.margin)
        out = [(mm.design, "ipopt-max-margin")]
        m_nom = float(self.lin.margins(start, self.check_v).margin[0])
        targets = []
        top = self.eps if self.margin_reachable else mm.margin
        if self.opts.margin_path and top > m_nom:
            k = self.opts.margin_path
            targets = [m_nom + (top - m_nom) * j / (k + 1) for j in range(1, k + 1)]
        if self.margin_reachable and m_nom < self.eps:
            targets.append(self.eps)
        for t in targets:
            sol = solve_margin(self.lin, sp, "closest", self.nlp_v, self.check_v, mm.design, eps=t)
            purpose = f"closest design with margin >= {t:.4g} 1/s" + (
                " (required)" if t == self.eps else " (path)"
            )
            self._record("ipopt", purpose, sol)
            if t == self.eps:
                self.margin_closest = sol
                out.append((sol.design, "ipopt-closest-margin"))
            elif sol.success:
                out.append((sol.design, "ipopt-margin-path"))
        if self.margin_reachable and m_nom >= self.eps:
            self.margin_closest = None  # the nominal already meets it
        if "margin" in self.active and not self.margin_reachable:
            self.active.remove("margin")  # the status message says so
        return out

    def _record(self, solver: str, purpose: str, sol: MarginSolution) -> None:
        self.solvers.append(
            SolverRun(
                solver,
                purpose,
                sol.status,
                sol.success,
                sol.iterations,
                sol.wall_seconds,
                sol.message,
            )
        )

    # ------------------------------------------------------------------ 2. sampling
    def sampling_stage(self, extra: list[tuple[np.ndarray, str]]) -> list[Candidate]:
        sp, o = self.space, self.opts
        sob = qmc.Sobol(sp.dim, scramble=True, seed=self.seed).random(o.n_samples)
        uf = sp.scaled_floor
        u = uf + sob * (1.0 - uf)
        # one-variable changes to either end of the box: the engineer's "caster only" options
        axis = []
        for i in range(sp.dim):
            for end in (sp.floor[i], sp.hi[i]):
                d = sp.clip(sp.nominal)
                if abs(d[i] - end) > 1e-12 * sp.width[i]:
                    d[i] = end
                    axis.append(d)
        designs = [sp.clip(sp.nominal)] + list(sp.from_scaled(u)) + axis + [d for d, _ in extra]
        stages = ["nominal"] + ["sobol"] * o.n_samples + ["axis"] * len(axis)
        stages += [s for _, s in extra]
        # not screened: every sample is simulated, for the Pareto front and the "why" messages
        out = self.run(np.array(designs), stages, o.sampling, screen=False)
        self._update_active()
        return out

    def _update_active(self) -> None:
        """Drop hard goals that no evaluated design attains (lowest priority first)."""
        sim = [c for c in self.cands if c.metrics is not None]
        self.shimmy_attainable = any(c.metrics.shimmy_ok for c in sim)
        if "shimmy" in self.active and not self.shimmy_attainable:
            self.active.remove("shimmy")
            self.notes.append("No sampled design in the box met the shimmy goals.")
        while len(self.active) > 1 and not any(self.feasible(c) for c in sim):
            dropped = self.active.pop()
            self.notes.append(
                f"No sampled design meets every hard goal; '{dropped}' (lower priority) is relaxed."
            )

    # ------------------------------------------------------------------ 3. refinement
    def nominal_feasible(self) -> Candidate | None:
        """The (projected) nominal at refinement fidelity, if it meets the hard goals."""
        c = self.run(self.space.clip(self.space.nominal), "nominal", self.opts.refine)[0]
        return c if self.feasible(c) else None

    def surrogate_proposal(self) -> np.ndarray | None:
        """Closest point of the convex surrogate's feasible set (u), or None."""
        sp = self.space
        sim = [c for c in self.cands if c.metrics is not None and c.fidelity == "sampling"]
        if len(sim) < sp.dim + 2:
            return None
        u = sp.to_scaled(np.array([c.d for c in sim]))
        y = np.array([c.metrics.violation_kmh for c in sim]) / max(self.hi - self.lo, 1e-9)
        ok = np.array([c.metrics.shimmy_ok for c in sim])
        q = fit_convex_surrogate(u, y, ok, self.u_start)
        if q is None:
            self.solvers.append(
                SolverRun(
                    "cvxpy/CLARABEL",
                    "fit convex surrogate",
                    "skipped",
                    False,
                    0,
                    0.0,
                    "needs feasible and infeasible samples",
                )
            )
            return None
        cuts = []
        mc = self.margin_closest
        if self.hard_margin() and mc is not None:
            g = self._margin_gradient_u(mc.design)
            if g is not None:
                uc = sp.to_scaled(mc.design)
                cuts.append((g, self.eps - mc.margin + g @ uc))
        t0 = time.perf_counter()
        us, status, iters = closest_in_sublevel(
            q, sp.scaled_nominal, sp.scaled_cost, sp.scaled_floor, np.ones(sp.dim), cuts=cuts
        )
        self.solvers.append(
            SolverRun(
                "cvxpy/CLARABEL",
                "fit a convex (PSD quadratic) surrogate of the sampled violation and find the "
                "closest point of its sublevel set",
                status,
                us is not None,
                q.iterations + iters,
                q.seconds + time.perf_counter() - t0,
                f"fit residual {q.residual:.3g}",
            )
        )
        return us

    def _margin_gradient_u(self, d: np.ndarray) -> np.ndarray | None:
        me = self.lin.margins(d, self.check_v)
        pairs = self.lin.shimmy_modes(d, float(me.worst_speed_kmh[0]) * KMH, band=0.0, limit=1)
        if not pairs:
            return None
        g, _ = self.lin.eigen_sensitivity(d, pairs[0])
        return -g * self.space.width

    def refine_stage(self) -> Candidate | None:
        """Line search toward nominal plus coordinate polishing; best feasible (refine) or None."""
        sp, o = self.space, self.opts
        ua = self.u_start
        feas = sorted((c for c in self.cands if self.feasible(c)), key=lambda c: c.distance)
        ends: list[np.ndarray] = []
        for c in feas:
            uc = sp.to_scaled(c.d)
            if all(np.max(np.abs(uc - e)) > 0.05 for e in ends):
                ends.append(uc)
            if len(ends) >= o.line_endpoints:
                break
        segs: list[dict] = [{"end": e, "t": [0.25, 0.5, 0.75, 1.0]} for e in ends]
        us = self.surrogate_proposal()
        if us is not None and np.max(np.abs(us - ua)) > 1e-6:
            dirn = us - ua
            with np.errstate(divide="ignore", invalid="ignore"):
                s_up = np.where(dirn > 0, (1.0 - ua) / dirn, np.inf)
                s_dn = np.where(dirn < 0, (sp.scaled_floor - ua) / dirn, np.inf)
            s_max = float(max(1.0, np.min(np.minimum(s_up, s_dn))))
            far = ua + s_max * dirn
            t_s = 1.0 / s_max
            segs.append(
                {"end": far, "t": sorted({0.5 * t_s, t_s, 0.5 * (1 + t_s), 1.0}), "surrogate": True}
            )
        if not segs:
            return None
        for rnd in range(max(1, o.line_rounds)):
            pts, owner = [], []
            for k, s in enumerate(segs):
                for t in s["t"]:
                    pts.append(sp.from_scaled(ua + t * (s["end"] - ua)))
                    owner.append((k, t))
            if not pts:
                break
            label = "surrogate-line" if rnd == 0 else "line-search"
            res = self.run(np.array(pts), label, o.refine)
            for s in segs:
                s.setdefault("seen", {})
            for (k, t), c in zip(owner, res):
                segs[k]["seen"][t] = self.feasible(c)
            for s in segs:
                ok_t = [t for t, f in s["seen"].items() if f]
                s["t_feas"] = min(ok_t) if ok_t else None
                bad_t = [
                    t
                    for t, f in s["seen"].items()
                    if not f and s["t_feas"] is not None and t < s["t_feas"]
                ]
                s["t_inf"] = max(bad_t) if bad_t else 0.0
            live = [s for s in segs if s["t_feas"] is not None]
            if not live:
                break
            live.sort(
                key=lambda s: float(
                    sp.distance(sp.from_scaled(ua + s["t_feas"] * (s["end"] - ua)))[0]
                )
            )
            segs = live[:2]
            for s in segs:
                a, b = s["t_inf"], s["t_feas"]
                s["t"] = [a + (b - a) * j / 4 for j in (1, 2, 3)] if b - a > 1e-3 else []
        best = self.best_feasible(fidelity=o.refine.name)
        return self.polish(best) if best is not None else None

    def best_feasible(self, fidelity: str) -> Candidate | None:
        pool = [
            c
            for c in self.cands
            if c.fidelity == fidelity and c.speeds == "grid" and self.feasible(c)
        ]
        return min(pool, key=lambda c: (c.distance, c.metrics.amplitude_deg)) if pool else None

    def _toward_nominal(self, d: np.ndarray, i: int, frac: float) -> np.ndarray | None:
        target = float(np.clip(self.space.nominal[i], self.space.floor[i], self.space.hi[i]))
        if abs(target - d[i]) <= 1e-12 * max(1.0, abs(d[i])):
            return None
        nd = d.copy()
        nd[i] = d[i] + frac * (target - d[i])
        return nd

    def polish(self, best: Candidate) -> Candidate:
        """Coordinate moves toward nominal by fractions of the remaining change.

        Per round every movable variable is tried at every fraction (one batch); the largest
        feasible move of each variable is kept, and if several variables can move their joint
        move is tried too. A variable with no feasible move is blocked at that design and
        retried, at the smallest fraction only, once another variable has moved.
        """
        o = self.opts
        key = self._design_key
        blocked: dict[int, tuple] = {}
        for _ in range(o.polish_rounds):
            pts, owner = [], []
            for i in range(self.space.dim):
                if i in blocked and blocked[i] == key(best.d):
                    continue
                fracs = o.polish_fractions[-1:] if i in blocked else o.polish_fractions
                for f in fracs:
                    nd = self._toward_nominal(best.d, i, f)
                    if nd is not None:
                        pts.append(nd)
                        owner.append(i)
            if not pts:
                break
            res = self.run(np.array(pts), "polish", o.refine)
            moves: dict[int, Candidate] = {}
            for c, i in zip(res, owner):
                if self.feasible(c) and (i not in moves or c.distance < moves[i].distance):
                    moves[i] = c
            for i in set(owner) - set(moves):
                blocked[i] = key(best.d)
            if not moves:
                break
            for i in moves:
                blocked.pop(i, None)
            step = min(moves.values(), key=lambda c: (c.distance, c.metrics.amplitude_deg))
            if len(moves) > 1:
                joint = best.d.copy()
                for i, c in moves.items():
                    joint[i] = c.d[i]
                cj = self.run(joint, "polish", o.refine)[0]
                if self.feasible(cj) and cj.distance < step.distance:
                    step = cj
            best = step
        return best

    @staticmethod
    def _design_key(d: np.ndarray) -> tuple:
        return tuple(np.round(d, 12))

    # ------------------------------------------------------------------ helpers
    def stability(
        self, d: np.ndarray, fold_params: tuple[str, ...] = ()
    ) -> StabilitySummary | None:
        """Stability-report summary at design d (None when switched off or unavailable), with
        fold curves in (speed, each of fold_params)."""
        flag = self.opts.stability_report
        if flag is False or flag == "off":
            return None
        ps_d = self.space.apply(self.ps, d)
        return stability_summary(self.model, ps_d, self.lo, self.hi, fold_params)

    def why(self, c: Candidate) -> str:
        """Plain-language reason why c misses the active goals."""
        m = c.metrics
        if m is None:
            return f"margin {c.margin:.4g} 1/s below the required {self.eps:g}"
        parts = []
        if m.coexistence_length_kmh > 0:
            iv = [f"{a} {fmt_intervals(ivs)}" for a, ivs in m.coexistence_kmh.items() if ivs]
            parts.append(f"protocol coexistence {'; '.join(iv)}")
        if m.over_limit_length_kmh > 0:
            parts.append(
                f"amplitude {m.amplitude_deg:.3g} deg above the limit over "
                f"{m.over_limit_length_kmh:g} km/h"
            )
        if m.failed_length_kmh > 0:
            parts.append(f"failed cases ({len(m.failures)})")
        if self.hard_margin() and not self.margin_ok(c.margin):
            parts.append(f"margin {c.margin:.4g} 1/s < {self.eps:g} 1/s")
        return "; ".join(parts) or "no violation"

    def fmt(self, d: np.ndarray) -> str:
        """A design in words, each value with its edge unit: "caster_deg = 1.56 deg, ..."."""
        units = {s.edge_name: s.edge_unit or s.unit for s in self.space.specs}
        return ", ".join(
            f"{k} = {v:.4g}" + ("" if units[k] in ("", "-") else f" {units[k]}")
            for k, v in self.space.edge(d).items()
        )
