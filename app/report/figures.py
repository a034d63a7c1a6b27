"""The report's figures (matplotlib Figures; titles carry the variant): the bifurcation
diagram and fold curves of :mod:`dynamics.plots`, the fold curves with the recommended design
point added, and the before/after amplitude curves of a recommendation."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from dynamics.plots import analysis_figure, fold_curves_figure  # noqa: E402
from dynamics.units import AMPLITUDE_RESOLUTION_DEG  # noqa: E402
from dynamics.variant import variant_label  # noqa: E402

__all__ = ["analysis", "fold_curves", "amplitude_curves"]


def analysis(report, preset: str | None = None):
    """The bifurcation diagram (dynamics.plots.analysis_figure)."""
    return analysis_figure(report, preset)


def fold_curves(report, rec: dict | None, preset: str | None = None):
    """The fold curves with the design point; with ``rec`` (a recommendation) also the
    recommended value of each curve's parameter (other design variables may differ too)."""
    fig = fold_curves_figure(report, preset)
    if rec is None:
        return fig
    params = sorted({fc.param for fc in report.fold_curves})
    for ax, name in zip(fig.axes, params):
        if name in rec.get("recommended", {}):
            v = rec["recommended"][name]
            ax.axhline(v, color="tab:green", lw=1.4, label=f"recommended: {v:.4g}")
            ax.legend(fontsize=8)
    return fig


def amplitude_curves(model, rec: dict, preset: str | None = None):
    """Steady amplitude vs speed per axle, nominal (grey) and recommended (green), one marker
    per excitation; the operating range shaded. Amplitudes below the amplitude resolution
    (decayed runs, 1e-6° of numerical rest) are drawn as 0, on an axis of at least 1°."""
    axles = list(rec["after"]["amplitude_curves"]["axles"])
    fig, axes = plt.subplots(
        len(axles), 1, figsize=(8.5, 3.0 * len(axles) + 0.8), sharex=True, squeeze=False
    )
    markers = ("o", "s", "^", "D")
    lo, hi = rec["speeds_kmh"]
    for ax, axle in zip(axes[:, 0], axles):
        ax.axvspan(lo, hi, color="tab:blue", alpha=0.05, lw=0)
        for key, label, col in (
            ("before", "nominal", "0.45"),
            ("after", "recommended", "tab:green"),
        ):
            cur: dict[str, Any] = rec[key]["amplitude_curves"]
            for e, exc in enumerate(cur["excitations_deg"]):
                pts = [
                    (v, row[e])
                    for v, row in zip(cur["speeds_kmh"], cur["axles"][axle])
                    if row[e] is not None
                ]
                ax.plot(
                    [p[0] for p in pts],
                    [p[1] if p[1] >= AMPLITUDE_RESOLUTION_DEG else 0.0 for p in pts],
                    ls="none",
                    marker=markers[e % len(markers)],
                    ms=3,
                    mfc="none" if e == 0 else col,
                    color=col,
                    label=f"{label}, excitation {exc:g}°",
                )
        ax.set_ylim(bottom=0.0, top=max(1.0, ax.get_ylim()[1]))
        ax.set_ylabel(f"{axle}: max |θ| (deg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("speed (km/h)")
    variant = variant_label(model, rec["mu"], rec["nominal"], preset)
    fig.suptitle(
        f"{model.title} — steady amplitude vs speed, nominal and recommended\n{variant} (nominal)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig
