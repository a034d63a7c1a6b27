"""The calibration figure: data over the fitted model, and the profile likelihoods.

Left panel: measured points with ±σ error bars over the fitted model curves per wheel across
speed (amplitudes on the left axis, periods on a twin axis; model fold speeds as vertical
lines, measured ones as points at the top). Right panel: Δχ² profile of each fitted parameter
(relative to its fitted value when several are fitted) with the 95 % threshold 3.841.
Works on the result's JSON form (``CalibrationResult.to_dict()``), so the CLI and the service
draw the same figure. Agg backend; PNG or SVG by the file extension.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .settings import PROFILE_THRESHOLD  # noqa: E402

__all__ = ["plot_calibration"]


def _data_panel(ax, d: dict[str, Any]) -> None:
    colors: dict[str, str] = {}

    def color(key: str) -> str:
        return colors.setdefault(key, f"C{len(colors) % 10}")

    ax_t = None
    for c in d.get("curves", []):
        if c["kind"] == "amplitude_deg":
            key = f"{c['condition']}, {c['excitation_deg']:g}°, {c['wheel']}"
            ax.plot(
                c["speeds_kmh"], c["values"], "-", color=color(key), lw=1.2, label=f"model {key}"
            )
        elif c["kind"] == "period_s":
            ax_t = ax_t or ax.twinx()
            ax_t.plot(c["speeds_kmh"], c["values"], "--", color="0.4", lw=1, label="model period")
        elif c["kind"] == "fold_kmh":
            for v in c["speeds_kmh"]:
                ax.axvline(v, color="tab:red", lw=0.8, alpha=0.6)
    top = ax.get_ylim()[1] if ax.lines else 1.0
    for r in d.get("residuals", []):
        q = r["quantity"]
        if q == "amplitude_deg":
            key = f"{_cond(r, d)}, {r['excitation_deg']:g}°, {r['wheel']}"
            ax.errorbar(
                r["speed_kmh"],
                r["value"],
                yerr=r["sigma"],
                fmt="o",
                ms=4,
                color=color(key),
                capsize=2,
            )
        elif q in ("period_s", "frequency_hz"):
            ax_t = ax_t or ax.twinx()
            val = r["value"] if q == "period_s" else 1.0 / r["value"]
            err = r["sigma"] if q == "period_s" else r["sigma"] / r["value"] ** 2
            ax_t.errorbar(r["speed_kmh"], val, yerr=err, fmt="s", ms=4, color="0.3", capsize=2)
        elif q == "fold_kmh":
            ax.errorbar(r["value"], top * 0.95, xerr=r["sigma"], fmt="v", color="tab:red", ms=6)
    if ax_t is not None:
        ax_t.set_ylabel("period (s)")
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel("amplitude max |θ| (deg)")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    ax.set_title("measured (points, ±σ) and fitted model (lines; red: folds)", fontsize=9)


def _cond(r: dict[str, Any], d: dict[str, Any]) -> str:
    mu = r.get("mu") or d.get("mu") or []
    txt = f"μ {mu[0]:g}" if len(set(mu)) == 1 else "μ " + "/".join(f"{m:g}" for m in mu)
    return txt + ("" if r.get("caster_deg") is None else f", caster {r['caster_deg']:g}°")


def _profile_panel(ax, d: dict[str, Any]) -> None:
    profs = d.get("profiles", {})
    rel = len(profs) > 1
    for i, (name, p) in enumerate(profs.items()):
        fit = d["parameters"][name]["value"]
        xs = [v / fit if rel and fit else v for v in p["values"]]
        ax.plot(xs, p["delta_chi2"], "o-", ms=3, color=f"C{i}", label=name)
        for end in d["parameters"][name].get("ci95_profile") or []:
            if end is not None:
                ax.axvline(end / fit if rel and fit else end, color=f"C{i}", ls=":", lw=0.8)
    ax.axhline(PROFILE_THRESHOLD, color="k", lw=0.8, ls="--", label="χ²(0.95, 1) = 3.841")
    ax.set_xlabel("parameter / fitted value" if rel else (next(iter(profs), "parameter")))
    ax.set_ylabel("Δχ² (others re-fitted)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("profile likelihoods", fontsize=9)


def plot_calibration(result: dict[str, Any] | Any, path: str | Path) -> Path:
    """Write the two-panel figure of a calibration result (or its dict) to ``path``."""
    d = result.to_dict() if hasattr(result, "to_dict") else result
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    _data_panel(a1, d)
    _profile_panel(a2, d)
    names = ", ".join(
        f"{k} = {p['value']:.4g} {p['unit']}" for k, p in d.get("parameters", {}).items()
    )
    fig.suptitle(
        f"{d.get('model', '')} calibration: {names} (χ² {d.get('chi2', 0):.3g}, "
        f"dof {d.get('dof')})",
        fontsize=10,
    )
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
