"""Matplotlib figures an engineer expects (Agg backend; PNG or SVG by file extension)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .sweep import SweepReport  # noqa: E402

__all__ = ["plot_sweep", "plot_analysis", "plot_fold_curves"]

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
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _step(speeds: list[float]) -> float:
    return min((b - a for a, b in zip(speeds, speeds[1:]) if b > a), default=1.0)


def _wheels_by_axle(report: SweepReport) -> dict[str, list[str]]:
    from .registry import get_model

    return {k: list(v) for k, v in get_model(report.model).axles.items()}


def plot_analysis(report, path: str | Path) -> Path:
    """Bifurcation diagram from continuation: cycle amplitude vs speed per axle.

    Stable cycles solid, unstable (the trigger threshold) dashed; folds ×; friction-excluded Hopf
    points ▲ on the axis; straight-running stability (friction included) as a band along the
    axis (green stable, red unstable); coexistence intervals shaded.
    """
    from .registry import get_model

    model = get_model(report.model)
    axles = list(model.axles)
    fig, axes = plt.subplots(
        len(axles), 1, figsize=(8, 3.4 * len(axles)), sharex=True, squeeze=False
    )
    for ax, axle in zip(axes[:, 0], axles):
        wheels = model.axles[axle]
        for lo, hi in report.coexistence_kmh:
            ax.axvspan(lo, hi, color="tab:red", alpha=0.10, lw=0)
        top = 0.0
        for br in report.cycle_branches:
            xs = [p.speed_kmh for p in br.points]
            for wi, w in enumerate(wheels):
                ys = [p.amplitude_deg[w] for p in br.points]
                top = max(top, max(ys, default=0.0))
                ax.plot(
                    xs,
                    ys,
                    color=f"C{wi}",
                    lw=1.6 if br.stable else 1.2,
                    ls="-" if br.stable else "--",
                )
        for wi, w in enumerate(wheels):
            ax.plot([], [], color=f"C{wi}", label=f"{w} stable cycle")
            ax.plot([], [], color=f"C{wi}", ls="--", label=f"{w} unstable cycle (threshold)")
        for s in report.special_points:
            if s.kind != "LPC":
                continue
            for br in report.cycle_branches:
                for p in br.points:
                    if abs(p.speed_kmh - s.speed_kmh) < 1e-6:
                        for w in wheels:
                            ax.plot(p.speed_kmh, p.amplitude_deg[w], "kx", ms=7)
        ax.plot([], [], "kx", label="fold of cycles")
        eq = next((e for e in report.equilibrium if e.friction == "included"), None)
        band = -0.04 * max(top, 1.0)
        if eq is not None:
            ax.axhline(band, color="tab:red", lw=4, alpha=0.6)
            for lo, hi in eq.stable_kmh:
                ax.plot([lo, hi], [band, band], color="tab:green", lw=4)
            ax.plot([], [], color="tab:green", lw=4, label="straight running stable")
        hx = [
            h.speed_kmh
            for h in report.hopf_points
            if h.friction == "excluded" and not h.other_unstable
        ]
        ax.plot(
            hx, [band] * len(hx), "^", color="k", mfc="w", ms=7, label="Hopf, friction excluded"
        )
        ax.set_ylabel("max |θ| on the cycle (deg)")
        co = ", ".join(f"{a:.1f}–{b:.1f}" for a, b in report.coexistence_kmh) or "none"
        ax.set_title(f"{axle}: coexistence {co} km/h", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=2)
    axes[-1, 0].set_xlabel("speed (km/h)")
    axes[-1, 0].set_xlim(*report.speed_range_kmh)
    mu = ", ".join(f"{m:g}" for m in sorted(set(report.mu)))
    fig.suptitle(f"{report.model}: limit cycles by continuation (μ = {mu})", fontsize=11)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_fold_curves(report, path: str | Path) -> Path | None:
    """Boundary of the multiple-limit-cycle region in design planes (speed, parameter): one
    panel per parameter with fold curves; the region inside the curve has coexisting cycles."""
    params = sorted({fc.param for fc in report.fold_curves})
    if not params:
        return None
    fig, axes = plt.subplots(1, len(params), figsize=(5.5 * len(params), 4.2), squeeze=False)
    for ax, name in zip(axes[0], params):
        for fc in report.fold_curves:
            if fc.param == name:
                ax.plot(fc.speed_kmh, fc.value, "-", color="tab:red", lw=1.6)
        nominal = report.parameters.get(name)
        if nominal is None and name == "mu":
            nominal = max(report.mu)
        if nominal is not None:
            ax.axhline(nominal, color="k", ls=":", lw=1, label=f"this vehicle: {nominal:g}")
            ax.legend(fontsize=8)
        unit = next(fc.unit for fc in report.fold_curves if fc.param == name)
        ax.set_xlabel("speed (km/h)")
        ax.set_ylabel(f"{name} ({unit})")
        ax.set_title("fold of cycles: boundary of coexistence", fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{report.model}: two-parameter fold curves", fontsize=11)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
