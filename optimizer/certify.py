"""Certification of a candidate at the sweep protocol's fidelity.

1. The candidate is re-simulated on the verification grid (a fresh full-model sweep) and, when
   available, checked by the stability report (folds of cycles). If a goal fails, it is moved
   away from the nominal design along the ray from nominal and checked again.
2. Local closeness: each changed variable is moved toward its nominal value by ``local_step`` of
   its change. A move that breaks the margin is shown by the eigenvalue check; a move that breaks
   a shimmy goal is located on the refinement grid and confirmed on verification-grid speeds
   (each speed is an independent case, so a violation there is a violation of the full sweep).
   A move that breaks nothing is checked on the whole verification grid and, if it passes,
   replaces the candidate (it is closer and verified), and the loop repeats.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dynamics.units import fmt_intervals

from .result import LocalCheck, StabilitySummary
from .search import Candidate, CaseSearch

__all__ = ["Certificate", "certify", "local_checks"]

#: Backoff per round: the candidate's offset from nominal grows by this fraction.
BACKOFF = 0.15


@dataclass
class Certificate:
    """Outcome of :func:`certify`: the verified candidate (verification-grid metrics), whether it
    meets the active goals, its stability summary, the local checks and notes."""

    candidate: Candidate
    ok: bool
    stability: StabilitySummary | None
    checks: list[LocalCheck] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _backoff(S: CaseSearch, d: np.ndarray, r: int) -> np.ndarray | None:
    ua, uc = S.u_start, S.space.to_scaled(d)
    nu = np.clip(ua + (1.0 + BACKOFF * (r + 1)) * (uc - ua), S.space.scaled_floor, 1.0)
    if np.max(np.abs(nu - uc)) < 1e-9:
        return None
    return S.space.from_scaled(nu)


def certify(S: CaseSearch, cand: Candidate) -> Certificate:
    """Verify ``cand`` (backing off if needed) and run the local closeness check."""
    o = S.opts
    cur = cand.d
    notes: list[str] = []
    last: Candidate | None = None
    stab = None
    for r in range(o.verify_rounds):
        c = S.run(cur, "verify", o.verify, screen=False)[0]
        last = c
        if not S.feasible(c):
            notes.append(f"Verification of {S.fmt(cur)} found {S.why(c)}; backing off.")
            nd = _backoff(S, cur, r)
            if nd is None:
                break
            cur = nd
            continue
        stab = S.stability(cur)
        if "shimmy" in S.active and stab and stab.coexistence_kmh:
            notes.append(
                f"The stability report of {S.fmt(cur)} finds coexistence "
                f"{fmt_intervals(stab.coexistence_kmh)} km/h; backing off."
            )
            nd = _backoff(S, cur, r)
            if nd is None:
                return Certificate(c, False, stab, [], notes)
            cur = nd
            continue
        if not o.local_check or ("shimmy" in S.hard and "shimmy" not in S.active):
            return Certificate(c, True, stab, [], notes)  # a compromise has no closeness claim
        checks, adopt = local_checks(S, cur)
        if adopt is None:
            return Certificate(c, True, stab, checks, notes)
        notes.append(
            f"Moving {adopt[0]} toward nominal still met every goal: the closer design "
            f"{S.fmt(adopt[1].d)} replaces {S.fmt(cur)}."
        )
        cur = adopt[1].d
    if last is not None and S.feasible(last):
        checks = local_checks(S, last.d)[0] if o.local_check else []
        return Certificate(last, True, stab or S.stability(last.d), checks, notes)
    return Certificate(last if last is not None else cand, False, stab, [], notes)


def _focus(violating: list[float], grid: np.ndarray, limit: int = 12) -> np.ndarray:
    """Verification-grid speeds at and next to (at most ``limit``) violating speeds."""
    if not violating:
        return np.array([])
    v = np.asarray(violating)
    if v.size > limit:
        start = max(0, v.size // 2 - limit // 2)
        v = v[start : start + limit]
    idx: set[int] = set()
    for s in v:
        k = int(np.argmin(np.abs(grid - s)))
        idx.update(j for j in (k - 1, k, k + 1) if 0 <= j < grid.size)
    return grid[sorted(idx)]


def _broken(c: Candidate) -> list[str]:
    m = c.metrics
    out = []
    if m.coexistence_length_kmh > 0:
        out.append("no_coexistence")
    if m.over_limit_length_kmh > 0:
        out.append("amplitude_under_limit")
    if m.failed_length_kmh > 0:
        out.append("no_failed_cases")
    return out or ["shimmy"]


def local_checks(
    S: CaseSearch, d: np.ndarray
) -> tuple[list[LocalCheck], tuple[str, Candidate] | None]:
    """Move each changed variable of d toward nominal by local_step: which goals break?

    Returns the checks and, if some move breaks nothing, (variable, closer verified candidate).
    """
    sp, o = S.space, S.opts
    checks: list[LocalCheck] = []
    pending: list[tuple[int, np.ndarray, dict]] = []
    for i in range(sp.dim):
        if abs(d[i] - sp.nominal[i]) <= 1e-9 * sp.scale[i]:
            continue
        spec = sp.specs[i]
        nd = d.copy()
        nd[i] = d[i] + o.local_step * (sp.nominal[i] - d[i])
        base = {
            "variable": spec.edge_name,
            "moved_from": spec.to_edge(d[i]),
            "moved_to": spec.to_edge(nd[i]),
            "step_fraction": o.local_step,
        }
        if not sp.admissible(nd)[0]:
            why = "the move leaves the admissible box (bounds / minimum caster)"
            checks.append(LocalCheck(**base, broken=["bounds"], speeds_kmh=[], evidence=why))
            continue
        m = float(S.lin.margins(nd, S.check_v).margin[0])
        if S.hard_margin() and not S.margin_ok(m):
            why = f"friction-excluded margin {m:.4g} < {S.eps:g} 1/s"
            checks.append(LocalCheck(**base, broken=["margin"], speeds_kmh=[], evidence=why))
            continue
        pending.append((i, nd, base))
    if not pending:
        return checks, None
    vgrid = S.grid(o.verify)
    focus = [np.array([]) for _ in pending]
    if "shimmy" in S.active:  # locate violations cheaply on the refinement grid
        ref = S.run(np.array([nd for _, nd, _ in pending]), "local-check", o.refine)
        focus = [_focus(c.metrics.violating_speeds_kmh if c.metrics else [], vgrid) for c in ref]
    passing: list[tuple[str, Candidate]] = []
    for (_, nd, base), fs in zip(pending, focus):
        broke: tuple[Candidate, list[float] | str] | None = None
        if fs.size:
            c = S.run(nd, "local-check", o.verify, speeds=fs, screen=False)[0]
            if not S.feasible(c):
                broke = (c, [float(v) for v in fs])
        if broke is None:
            c = S.run(nd, "local-check", o.verify, screen=False)[0]
            if not S.feasible(c):
                broke = (c, "all")
        if broke is None:
            passing.append((base["variable"], c))
            why = "meets every active goal on the verification grid"
            checks.append(LocalCheck(**base, broken=[], speeds_kmh="all", evidence=why))
            continue
        c, speeds = broke
        checks.append(LocalCheck(**base, broken=_broken(c), speeds_kmh=speeds, evidence=S.why(c)))
    if passing:
        return checks, min(passing, key=lambda t: t[1].distance)
    return checks, None
