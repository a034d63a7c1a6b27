"""Matplotlib figures an engineer expects (Agg backend; PNG or SVG by file extension)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .sweep import SweepReport  # noqa: E402

__all__ = [
    "DPI",
    "plot_sweep",
    "plot_analysis",
    "plot_fold_curves",
    "analysis_figure",
    "fold_curves_figure",
]

_MARKERS = ("o", "s", "^", "D", "v", "P", "X")


def plot_sweep(report: SweepReport, path: str | Path) -> Path:
    """Bifurcation diagram of a sweep: amplitude vs speed, one panel per axle.

    One marker per excitation, one colour per wheel; protocol-coexistence intervals shaded.
    """
    axles = list(report.protocol_coexistence_kmh)
    fig, axes = plt.subplots(
        len(axles), 1, figsize=(8, 3.2 * len(axles)), sharex=True, squeeze=False
    )
    measure = "max |θ|" if report.amplitude_measure == "max_abs" else "half peak-to-peak θ"
    wheels_of = _wheels_by_axle(report)
    for ax, axle in zip(axes[:, 0], axles):
        for lo, hi in report.protocol_coexistence_kmh[axle]:
            step = _step(report.speeds_kmh)
            ax.axvspan(lo - step / 2, hi + step / 2, color="tab:red", alpha=0.12, lw=0)
        for wi, wheel in enumerate(wheels_of[axle]):
            for e, exc in enumerate(report.excitations_deg):
                xs = [
                    v
                    for v, row in zip(report.speeds_kmh, report.amplitude_deg[wheel])
                    if row[e] is not None
                ]
                ys = [row[e] for row in report.amplitude_deg[wheel] if row[e] is not None]
                ax.plot(
                    xs,
                    ys,
                    linestyle="none",
                    marker=_MARKERS[e % len(_MARKERS)],
                    markersize=4 if e == 0 else 3,
                    mfc="none" if e == 0 else None,
                    color=f"C{wi}",
                    label=f"{wheel}, excitation {exc:g}°",
                )
        ax.set_ylabel(f"{measure} (deg)")
        title = f"{axle}: max swing {report.max_swing_deg[axle]:.2f}°"
        if report.protocol_coexistence_kmh[axle]:
            title += " — shaded: excitations end on different attractors"
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    mu = ", ".join(f"{m:g}" for m in sorted(set(report.mu)))
    fig.suptitle(f"{report.model}: steady amplitude vs speed (μ = {mu})", fontsize=11)
    axes[-1, 0].set_xlabel("speed (km/h)")
    fig.tight_layout()
    return _save(fig, path)


def _step(speeds: list[float]) -> float:
    return min((b - a for a, b in zip(speeds, speeds[1:]) if b > a), default=1.0)


def _wheels_by_axle(report: SweepReport) -> dict[str, list[str]]:
    from .registry import get_model

    return {k: list(v) for k, v in get_model(report.model).axles.items()}


#: Resolution of saved raster figures (dpi); SVG and PDF are vector.
DPI = 200
#: Straight running's own colour (the cycles use C0, C1, ...).
STRAIGHT = "0.15"


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _title(report, model, what: str, preset: str | None = None) -> str:
    from .variant import variant_label

    label = variant_label(model, report.mu, report.parameters, preset)
    return f"{model.title} — {what}\n{label}"


def analysis_figure(report, preset: str | None = None):
    """The bifurcation diagram of a stability report (see :func:`plot_analysis`) as a
    matplotlib Figure; every artist that carries data has a ``gid`` ("cycle", "straight",
    "hopf", "fold") so tests can read what is drawn."""
    from .explain import unstable_kmh
    from .registry import get_model

    model = get_model(report.model)
    axles = list(model.axles)
    fig, axes = plt.subplots(
        len(axles), 1, figsize=(8.5, 3.6 * len(axles) + 0.6), sharex=True, squeeze=False
    )
    lo_v, hi_v = report.speed_range_kmh
    eq_in = next((e for e in report.equilibrium if e.friction == "included"), None)
    eq_ex = next((e for e in report.equilibrium if e.friction == "excluded"), None)
    for ax, axle in zip(axes[:, 0], axles):
        wheels = model.axles[axle]
        for a, b in report.coexistence_kmh:
            ax.axvspan(a, b, color="tab:red", alpha=0.10, lw=0)
        if report.coexistence_kmh:
            ax.fill_between([], [], color="tab:red", alpha=0.10, label="coexisting attractors")
        if eq_ex is not None:
            for a, b in unstable_kmh(report, "excluded"):
                ax.axvspan(a, b, ymin=0, ymax=0.06, color="0.55", alpha=0.5, lw=0)
            ax.fill_between([], [], color="0.55", alpha=0.5, label="unstable without friction")
        for br in report.cycle_branches:
            xs = [p.speed_kmh for p in br.points]
            for wi, w in enumerate(wheels):
                ys = [max(0.0, p.amplitude_deg[w]) for p in br.points]
                ax.plot(
                    xs,
                    ys,
                    color=f"C{wi}",
                    lw=1.6 if br.stable else 1.2,
                    ls="-" if br.stable else "--",
                    gid="cycle",
                )
        for wi, w in enumerate(wheels):
            ax.plot([], [], color=f"C{wi}", label=f"{w} stable cycle")
            ax.plot([], [], color=f"C{wi}", ls="--", label=f"{w} unstable cycle (threshold)")
        for sp in report.special_points:
            if sp.kind != "LPC":
                continue
            for br in report.cycle_branches:
                for p in br.points:
                    if abs(p.speed_kmh - sp.speed_kmh) < 1e-6:
                        for w in wheels:
                            ax.plot(p.speed_kmh, p.amplitude_deg[w], "kx", ms=7, gid="fold")
        ax.plot([], [], "kx", label="fold of cycles")
        if eq_in is not None:  # straight running at zero amplitude, friction included
            kw = {"color": STRAIGHT, "lw": 3.0, "clip_on": False, "zorder": 4, "gid": "straight"}
            ax.plot([lo_v, hi_v], [0, 0], ls=":", **kw)
            for a, b in eq_in.stable_kmh:
                ax.plot([a, b], [0, 0], **kw)
            ax.plot([], [], color=STRAIGHT, lw=2.4, label="straight running, stable")
            if unstable_kmh(report, "included"):
                ax.plot([], [], color=STRAIGHT, lw=2.4, ls=":", label="straight running, unstable")
        for h in report.hopf_points:
            lost = h.direction == "stability_lost"
            ax.plot(
                [h.speed_kmh],
                [0.0],
                "^" if lost else "v",
                color="k" if h.friction == "excluded" else "tab:red",
                mfc="w" if h.friction == "excluded" else "tab:red",
                ms=8,
                clip_on=False,
                zorder=5,
                gid="hopf",
            )
        for fr, col, mfc in (("excluded", "k", "w"), ("included", "tab:red", "tab:red")):
            if any(h.friction == fr for h in report.hopf_points):
                ax.plot(
                    [],
                    [],
                    "^",
                    color=col,
                    mfc=mfc,
                    label=f"Hopf ({fr} friction), ▲ lost ▼ regained",
                )
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel("max |θ| on the cycle (deg)")
        co = ", ".join(f"{a:.1f}–{b:.1f}" for a, b in report.coexistence_kmh) or "none"
        freq = [
            1.0 / p.period_s
            for br in report.cycle_branches
            if br.stable
            for p in br.points
            if p.period_s > 0
        ]
        ftxt = f"; stable cycle {min(freq):.2f}–{max(freq):.2f} Hz" if freq else ""
        ax.set_title(f"{axle}: coexistence {co} km/h{ftxt}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=2)
    axes[-1, 0].set_xlabel("speed (km/h)")
    axes[-1, 0].set_xlim(lo_v, hi_v)
    fig.suptitle(_title(report, model, "limit cycles by continuation", preset), fontsize=10)
    fig.tight_layout()
    return fig


def plot_analysis(report, path: str | Path, preset: str | None = None) -> Path:
    """Bifurcation diagram from continuation: cycle amplitude vs speed per axle.

    Stable cycles solid, unstable (the trigger threshold) dashed; folds ×; straight running at
    zero amplitude in its own colour (solid stable, dotted unstable, friction included); Hopf
    points on it, ▲ stability lost and ▼ regained (hollow: friction excluded, red: included);
    speeds where straight running is unstable with friction excluded shaded grey along the
    axis; coexistence intervals shaded red. Title: the model and the variant (μ and every
    parameter that differs from the reference or preset).
    """
    return _save(analysis_figure(report, preset), path)


def fold_curves_figure(report, preset: str | None = None):
    """The two-parameter fold curves of a report as a Figure (see :func:`plot_fold_curves`)."""
    from .registry import get_model

    model = get_model(report.model)
    params = sorted({fc.param for fc in report.fold_curves})
    fig, axes = plt.subplots(1, len(params), figsize=(5.5 * len(params), 4.6), squeeze=False)
    for ax, name in zip(axes[0], params):
        for fc in report.fold_curves:
            if fc.param == name:
                ax.plot(fc.speed_kmh, fc.value, "-", color="tab:red", lw=1.6, gid="fold_curve")
                for t in getattr(fc, "special_points", []):
                    ax.plot(t.speed_kmh, t.value, "o", color="tab:red", mfc="w", ms=7, gid="tip")
                    ax.annotate(
                        f"tip {t.value:.4g} at {t.speed_kmh:.4g} km/h",
                        (t.speed_kmh, t.value),
                        textcoords="offset points",
                        xytext=(8, 8),
                        fontsize=7,
                    )
        nominal = report.parameters.get(name)
        if nominal is None and name == "mu":
            nominal = max(report.mu)
        if nominal is not None:
            ax.axhline(nominal, color="k", ls=":", lw=1, label=f"design point: {nominal:g}")
            ax.plot([], [], "o", color="tab:red", mfc="w", label="tip of the curve")
            ax.legend(fontsize=8)
        unit = next(fc.unit for fc in report.fold_curves if fc.param == name)
        ax.set_xlabel("speed (km/h)")
        ax.set_ylabel(f"{name} ({unit})" if unit not in ("", "-") else name)
        ax.set_title("fold of cycles: boundary of coexistence", fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(_title(report, model, "two-parameter fold curves", preset), fontsize=10)
    fig.tight_layout()
    return fig


def plot_fold_curves(report, path: str | Path, preset: str | None = None) -> Path | None:
    """Boundary of the multiple-limit-cycle region in design planes (speed, parameter): one
    panel per parameter with fold curves, their tips (turning points) and the design point
    (dotted line); the region inside the curve has coexisting cycles."""
    if not report.fold_curves:
        return None
    return _save(fold_curves_figure(report, preset), path)
