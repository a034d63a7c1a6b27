"""The stability report in sentences an engineer reads without bifurcation jargon: where
straight running is stable (with and without kingpin friction), which shimmy cycles exist, where
several outcomes coexist and how large a disturbance triggers shimmy."""

from __future__ import annotations

__all__ = ["explain_analysis", "unstable_kmh"]


def _iv(ivs) -> str:
    return ", ".join(f"{a:.1f}–{b:.1f} km/h" for a, b in ivs)


def _complement(stable, lo: float, hi: float) -> list[tuple[float, float]]:
    out, cur = [], lo
    for a, b in sorted(stable):
        if a > cur + 1e-9:
            out.append((cur, a))
        cur = max(cur, b)
    if cur < hi - 1e-9:
        out.append((cur, hi))
    return out


def unstable_kmh(report, friction: str) -> list[tuple[float, float]]:
    """Speed intervals (km/h) of the report's range where straight running is unstable with
    the given friction treatment.

    With Hopf points that change the stability of straight running (no other mode already
    unstable there), the intervals run from each "stability_lost" to the next
    "stability_regained" (before the first point: the opposite of its direction), so they do
    not depend on how fine the equilibrium curve's grid is (the optimizer's reports sample it
    at the range's ends only). Without such points: the complement of the curve's stable
    intervals, each end moved onto a refined Hopf point within one grid step of it."""
    eq = next((e for e in report.equilibrium if e.friction == friction), None)
    if eq is None:
        return []
    lo, hi = report.speed_range_kmh
    pts = sorted(
        (h.speed_kmh, h.direction)
        for h in report.hopf_points
        if h.friction == friction and not h.other_unstable and lo <= h.speed_kmh <= hi
    )
    if pts and all(d in ("stability_lost", "stability_regained") for _, d in pts):
        return _from_directions(pts, lo, hi)
    grid = eq.speeds_kmh
    step = max((b - a for a, b in zip(grid, grid[1:])), default=1.0)
    hopf = [h.speed_kmh for h in report.hopf_points if h.friction == friction]

    def snap(v: float) -> float:
        near = [h for h in hopf if abs(h - v) <= step]
        return min(near, key=lambda h: abs(h - v)) if near else v

    out = []
    for a, b in _complement(eq.stable_kmh, lo, hi):
        a2 = a if a <= lo else snap(a)
        b2 = b if b >= hi else snap(b)
        out.append((a2, b2))
    return out


def _from_directions(
    pts: list[tuple[float, str]], lo: float, hi: float
) -> list[tuple[float, float]]:
    """Unstable intervals (km/h) on [lo, hi] from sorted (speed, direction) stability changes."""
    out: list[tuple[float, float]] = []
    start = lo if pts[0][1] == "stability_regained" else None
    for v, d in pts:
        if d == "stability_lost" and start is None:
            start = v
        elif d == "stability_regained" and start is not None:
            if v > start:
                out.append((start, v))
            start = None
    if start is not None and hi > start:
        out.append((start, hi))
    return out


def _branch_sentence(report, k: int, message: str) -> str | None:
    runs = [r for r in report.cycle_branches if r.branch == k]
    pts = [p for r in runs for p in r.points]
    if not pts:
        return None
    lo, hi = min(p.speed_kmh for p in pts), max(p.speed_kmh for p in pts)
    stable = [p for r in runs if r.stable for p in r.points]
    unstable = [p for r in runs if not r.stable for p in r.points]
    parts = []
    if stable:
        top = max(max(p.amplitude_deg.values()) for p in stable)
        f = sorted(1.0 / p.period_s for p in stable if p.period_s > 0)
        freq = f" at {f[0]:.2f}–{f[-1]:.2f} Hz" if f else ""
        parts.append(f"a stable shimmy cycle of up to {top:.2f}° kingpin amplitude{freq}")
    if unstable:
        low = min(max(p.amplitude_deg.values()) for p in unstable)
        parts.append(
            f"a smaller unstable cycle (down to {low:.2f}°), the threshold a disturbance "
            "must exceed to start shimmy"
        )
    what = " and ".join(parts) or "cycles"
    text = f"Between {lo:.1f} and {hi:.1f} km/h there is {what}."
    folds = sorted(s.speed_kmh for s in report.special_points if s.kind == "LPC")
    inside = [v for v in folds if lo - 1e-6 <= v <= hi + 1e-6]
    if stable and unstable and inside:
        text += (
            f" The two meet and vanish at {', '.join(f'{v:.1f}' for v in inside)} km/h (folds "
            "of cycles)."
        )
    if "closed loop" in message:
        text += (
            " This family of cycles does not grow out of straight running (a closed loop, "
            "'isola'): raising the speed slowly from a straight, undisturbed run never reaches "
            "it, but a large enough bump or steering input does."
        )
    elif "Hopf" in message:
        text += " It grows out of straight running at a Hopf point."
    return text


def explain_analysis(report) -> list[str]:
    """Plain sentences about an :class:`~dynamics.analysis.AnalysisReport` (edge units)."""
    lo, hi = report.speed_range_kmh
    out = []
    eq = {e.friction: e for e in report.equilibrium}
    if "included" in eq:
        bad = unstable_kmh(report, "included")
        out.append(
            f"Straight running (kingpin friction included) is stable at every speed from "
            f"{lo:g} to {hi:g} km/h: small disturbances die out."
            if not bad
            else f"Straight running (kingpin friction included) is unstable at {_iv(bad)}: "
            "shimmy starts by itself there."
        )
    if "excluded" in eq:
        bad = unstable_kmh(report, "excluded")
        if bad:
            out.append(
                f"Without kingpin friction it would be unstable at {_iv(bad)}: there the "
                "mechanism itself tends to shimmy and friction is what keeps it straight."
            )
    for k, msg in enumerate(report.branch_messages):
        s = _branch_sentence(report, k, msg)
        if s:
            out.append(s)
    if report.coexistence_kmh:
        out.append(
            f"At {_iv(report.coexistence_kmh)} the vehicle can end up either running straight "
            "or shimmying, depending on how hard it is disturbed (coexisting attractors)."
        )
    elif not report.cycle_branches:
        out.append("No shimmy cycle was found in this speed range.")
    if report.status != "ok":
        out.append(
            "This report is partial: a probe simulation or a branch could not be followed, so "
            f"a cycle may be missing ({report.message})."
        )
    return out
