"""All branches in a speed range and what follows from them: the stability report.

:func:`find_branches` seeds branches from probe simulations (every probe that ends on a cycle not
on a known branch gives a shooting solve and a two-way continuation) and from the Hopf points of
straight running. From the branches: the speed intervals where several attractors coexist
(:func:`coexistence_kmh`), the trigger threshold (the saddle cycle's amplitude,
:func:`trigger_threshold`) and :func:`stability_report`, which puts it all together.
Speeds are m/s inside; names ending ``_kmh`` are km/h.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..linear import EquilibriumStability, equilibrium_stability
from ..model import Model
from ..orbits import seed_from_trajectory, shoot
from ..params import ParamSet
from ..simulate import simulate, trajectory
from ..units import KMH
from .branches import branch_from_hopf, continue_cycles
from .results import (
    BRANCH_COMPLETE,
    BRANCH_INCOMPLETE,
    Branch,
    BranchPoint,
    StabilityReport,
    ThresholdCurve,
)
from .settings import AMPLITUDE_FLOOR, DEFAULT, ContinuationSettings
from .special import FOLD, HOPF

__all__ = ["find_branches", "coexistence_kmh", "trigger_threshold", "stability_report"]


def _on_branches(
    branches: list[Branch],
    speed: float,
    amp: np.ndarray,
    period: float | None,
    rtol: float,
    period_rtol: float,
) -> bool:
    """True if a branch has a cycle at this speed with amplitudes within rtol (and period within
    period_rtol, if given)."""
    for br in branches:
        for a, b, s in br.crossings(speed):
            ai = a.amplitude + s * (b.amplitude - a.amplitude)
            if np.max(np.abs(ai - amp)) > rtol * max(float(np.max(amp)), AMPLITUDE_FLOOR):
                continue
            if period is not None:
                Ti = a.period_s + s * (b.period_s - a.period_s)
                if abs(Ti - period) > period_rtol * period:
                    continue
            return True
    return False


def _slow_transient(
    model: Model, x: np.ndarray, p: np.ndarray, nw: int, s: ContinuationSettings
) -> bool:
    """Whether the run from state x (nx,) at parameters p decays over s.probe_recheck_s more
    seconds: its last amplitude window below probe_decaying_ratio times its first."""
    res = simulate(model, x[None, :], p[None, :], s.probe_recheck_s, window=s.probe_window_s)
    if not res.ok[0]:
        return False
    amp = np.maximum(np.abs(res.window_max[0]), np.abs(res.window_min[0]))[:, :nw].max(axis=1)
    return bool(amp[-1] < s.probe_decaying_ratio * amp[0])


def find_branches(
    model: Model,
    ps: ParamSet,
    v_min: float,
    v_max: float,
    equilibrium: EquilibriumStability | None = None,
    *,
    hopf: bool = True,
    settings: ContinuationSettings = DEFAULT,
    **tuning: Any,
) -> tuple[list[Branch], list[str], int]:
    """All cycle branches found in [v_min, v_max] (m/s).

    Probes n_probe speeds with the ensemble simulator from each of probe_excitations_rad for
    t_probe s; every run that ends on a cycle not on a known branch seeds a shooting solve and
    a two-way continuation. Then, if ``hopf``, every Hopf point of x = 0 without a branch
    ending near it starts a branch. tuning: fields of ``settings`` to override (n_probe,
    excitations_rad, t_probe, ds, max_points, ...). Returns (branches, notes, lost): lost counts
    the probes that failed or ended on a cycle that shooting could not converge (a cycle may be
    missing); a probe still settling at the end of its record is not counted.
    """
    s = settings.with_(**tuning)
    notes: list[str] = []
    lost = 0
    branches: list[Branch] = []
    hopf_pts = equilibrium.hopf if equilibrium is not None else []
    margin = s.probe_margin * (v_max - v_min)
    speeds = np.linspace(v_min + margin, v_max - margin, s.n_probe)
    cases = [(v, a) for a in s.probe_excitations_rad for v in speeds]
    x0 = np.array([model.excite(a, ps) for _, a in cases])
    P = np.array([model.pvec(ps, v) for v, _ in cases])
    res = simulate(model, x0, P, s.t_probe, window=min(s.probe_window_s, s.t_probe / 2))
    nw = max(1, len(model.wheels))
    amp_last = np.maximum(np.abs(res.window_max[:, -1]), np.abs(res.window_min[:, -1]))
    amp_prev = np.maximum(np.abs(res.window_max[:, -2]), np.abs(res.window_min[:, -2]))
    scale_amp = float(np.max(np.where(res.ok[:, None], amp_last[:, :nw], 0.0)))
    decayed = s.probe_decayed_fraction * max(scale_amp, s.probe_amplitude_floor)
    order = np.argsort(-np.max(amp_last[:, :nw], axis=1))
    for i in order:
        v = cases[i][0]
        a_i = amp_last[i, :nw]
        if not res.ok[i]:
            notes.append(f"probe at {v / KMH:.1f} km/h: {res.message[i]}")
            lost += 1
            continue
        if a_i.max() < decayed or a_i.max() < s.probe_decaying_ratio * amp_prev[i, :nw].max():
            continue  # decayed or decaying
        if _on_branches(branches, v, amp_last[i], None, s.probe_match_rtol, 0.0):
            continue
        t, X, msg = trajectory(model, res.xf[i], P[i], s.probe_record_s, record_every=1)
        seed = seed_from_trajectory(model, t, X, P[i]) if msg == "ok" else None
        if seed is None or not seed.ok:
            # not lost: a probe that did not settle on a cycle within the record (decaying)
            notes.append(f"probe at {v / KMH:.1f} km/h: no seed ({seed.message if seed else msg})")
            continue
        orb = shoot(model, ps, v, seed.x0, seed.period_s, max_iter=s.probe_shoot_max_iter)
        if not orb.converged:
            if _slow_transient(model, res.xf[i], P[i], nw, s):
                notes.append(
                    f"probe at {v / KMH:.1f} km/h: slow transient, no cycle (shooting failed, "
                    f"and the run decays over a further {s.probe_recheck_s:g} s: the ghost of "
                    "a nearby fold of cycles)"
                )
                continue
            notes.append(f"probe at {v / KMH:.1f} km/h: shooting failed ({orb.message})")
            lost += 1
            continue
        if _on_branches(
            branches, v, orb.amplitude, orb.period_s, s.orbit_match_rtol, s.orbit_match_period_rtol
        ):
            continue
        br = continue_cycles(
            model,
            ps,
            orb,
            v_min,
            v_max,
            hopf=hopf_pts,
            ref_amplitude=scale_amp,
            settings=s,
        )
        branches.append(br)
        notes.append(f"branch seeded at {v / KMH:.1f} km/h: {br.message}")
    if hopf and equilibrium is not None:
        for vh, _ in equilibrium.hopf:
            if any(
                p.kind == HOPF and abs(p.speed - vh) < s.hopf_branch_match
                for br in branches
                for p in br.points
            ):
                continue  # a known branch already ends at this Hopf point
            br = branch_from_hopf(model, ps, vh, v_min, v_max, hopf=hopf_pts, settings=s)
            branches.append(br)
            notes.append(f"branch from Hopf point {vh / KMH:.2f} km/h: {br.message}")
    return branches, notes, lost


def coexistence_kmh(
    branches: list[Branch],
    equilibrium: EquilibriumStability | None,
    v_min: float,
    v_max: float,
    settings: ContinuationSettings = DEFAULT,
) -> list[tuple[float, float]]:
    """Speed intervals (km/h) with more than one attractor: stable x = 0 and/or stable cycles.

    Counts, between consecutive breakpoints (all branch speeds and Hopf points), the stable
    equilibrium plus every stable branch segment covering the interval; edges fall on folds,
    stability changes of cycles or Hopf points. Independent of any excitation protocol.
    """
    segs = [s for br in branches for s in br.segments()]
    bps = {v_min, v_max}
    bps.update(v for a, b, _ in segs for v in (a, b) if v_min < v < v_max)
    if equilibrium is not None:
        bps.update(v for v, _ in equilibrium.hopf if v_min < v < v_max)
    bps = sorted(bps)
    eq_iv = equilibrium.stable_intervals() if equilibrium is not None else []
    flags = []
    for a, b in zip(bps[:-1], bps[1:]):
        mid = 0.5 * (a + b)
        n = sum(1 for lo, hi in eq_iv if lo <= mid <= hi)
        n += sum(1 for lo, hi, st in segs if st and lo < mid < hi)
        flags.append((a, b, n >= 2))
    out: list[tuple[float, float]] = []
    for a, b, f in flags:
        if not f:
            continue
        if out and abs(out[-1][1] - a / KMH) < settings.interval_merge_kmh:
            out[-1] = (out[-1][0], b / KMH)
        else:
            out.append((a / KMH, b / KMH))
    return out


def trigger_threshold(
    branches: list[Branch], equilibrium: EquilibriumStability | None = None
) -> ThresholdCurve:
    """Saddle-cycle amplitude vs speed (the smallest disturbance that triggers shimmy).

    Runs of consecutive points with exactly one unstable multiplier (and the folds that end
    them), restricted to speeds where x = 0 is stable if ``equilibrium`` is given.
    """
    segs = []
    names: tuple[str, ...] = ()
    for br in branches:
        names = names or br.output_names
        run: list[BranchPoint] = []
        for p in br.points + [None]:
            keep = p is not None and (p.n_unstable == 1 or p.kind == FOLD)
            if keep and equilibrium is not None:
                keep = equilibrium.stable_at(p.speed)
            if keep:
                run.append(p)
                continue
            if sum(1 for q in run if q.n_unstable == 1 and not q.kind) >= 1 and len(run) >= 2:
                run.sort(key=lambda q: q.speed)
                segs.append(
                    (np.array([q.speed / KMH for q in run]), np.array([q.amplitude for q in run]))
                )
            run = [p] if p is not None and p.kind == FOLD else []
    segs.sort(key=lambda s: s[0][0])
    return ThresholdCurve(segs, names)


def stability_report(
    model: Model,
    ps: ParamSet,
    v_min: float,
    v_max: float,
    *,
    hopf: bool = True,
    settings: ContinuationSettings = DEFAULT,
    equilibrium: EquilibriumStability | None = None,
    **tuning: Any,
) -> StabilityReport:
    """Straight-running stability, all cycle branches, folds, coexistence intervals and the
    trigger threshold in [v_min, v_max] (m/s). equilibrium: straight running's linear stability
    with friction as in ps (:func:`dynamics.linear.equilibrium_stability`; computed on n_eq speeds
    when not given). tuning: fields of ``settings`` to override (n_probe, excitations_rad,
    t_probe, n_eq, ds, max_points, ...). status "complete" if every branch is complete and every
    probe that ended on a cycle gave a branch, else "incomplete" (a cycle may be missing)."""
    if not (0 <= v_min < v_max):
        raise ParameterError("speed", f"need 0 <= v_min < v_max, got {v_min}, {v_max}")
    s = settings.with_(**tuning)
    t0 = time.perf_counter()
    eq = equilibrium or equilibrium_stability(model, ps, v_min, v_max, s.n_eq)
    branches, notes, lost = find_branches(model, ps, v_min, v_max, eq, hopf=hopf, settings=s)
    co = coexistence_kmh(branches, eq, v_min, v_max, s)
    thr = trigger_threshold(branches, eq)
    special = [sp for br in branches for sp in br.special]
    folds = sorted(sp.speed_kmh for sp in special if sp.kind == FOLD)
    bad = [br for br in branches if br.status != BRANCH_COMPLETE]
    status = BRANCH_INCOMPLETE if bad or lost else BRANCH_COMPLETE
    msg = "; ".join(notes) if notes else "no cycles found"
    return StabilityReport(
        model.name,
        v_min,
        v_max,
        eq,
        branches,
        co,
        thr,
        folds,
        special,
        time.perf_counter() - t0,
        status,
        msg,
    )
