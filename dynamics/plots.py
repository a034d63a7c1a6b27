"""Matplotlib figures an engineer expects (Agg backend; PNG or SVG by file extension)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .sweep import SweepReport  # noqa: E402

__all__ = ["plot_sweep"]

_MARKERS = ("o", "s", "^", "D", "v", "P", "X")


def plot_sweep(report: SweepReport, path: str | Path) -> Path:
    """Bifurcation diagram of a sweep: amplitude vs speed, one panel per axle.

    One marker per excitation, one colour per wheel; protocol-coexistence intervals shaded.
    """
    axles = list(report.protocol_coexistence_kmh)
    fig, axes = plt.subplots(len(axles), 1, figsize=(8, 3.2 * len(axles)), sharex=True,
                             squeeze=False)  # fmt: skip
    measure = "max |θ|" if report.amplitude_measure == "max_abs" else "half peak-to-peak θ"
    wheels_of = _wheels_by_axle(report)
    for ax, axle in zip(axes[:, 0], axles):
        for lo, hi in report.protocol_coexistence_kmh[axle]:
            step = _step(report.speeds_kmh)
            ax.axvspan(lo - step / 2, hi + step / 2, color="tab:red", alpha=0.12, lw=0)
        for wi, wheel in enumerate(wheels_of[axle]):
            for e, exc in enumerate(report.excitations_deg):
                xs = [v for v, row in zip(report.speeds_kmh, report.amplitude_deg[wheel])
                      if row[e] is not None]  # fmt: skip
                ys = [row[e] for row in report.amplitude_deg[wheel] if row[e] is not None]
                ax.plot(xs, ys, linestyle="none", marker=_MARKERS[e % len(_MARKERS)],
                        markersize=4 if e == 0 else 3, mfc="none" if e == 0 else None,
                        color=f"C{wi}", label=f"{wheel}, excitation {exc:g}°")  # fmt: skip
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
    from .model import get_model

    return {k: list(v) for k, v in get_model(report.model).axles.items()}
