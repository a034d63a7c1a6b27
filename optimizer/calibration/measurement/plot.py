"""The reduction's figure: speed and angle traces with the holds shaded and the windows marked,
and one zoom per hold on its last two windows."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .channels import Signals
from .reduce import Reduction

__all__ = ["plot_reduction", "trace_data"]

_COLORS = {"shimmy": "tab:green", "decayed": "tab:blue", "not settled": "tab:orange"}


def trace_data(sig: Signals, red: Reduction, max_points: int = 4000) -> dict:
    """Decimated traces for an interactive plot: t (s), speed (km/h), angles (deg, offsets
    removed) per wheel, every ``len(t) // max_points``-th sample; holds with their windows."""
    step = max(1, sig.t.size // max_points)
    return {
        "t_s": sig.t[::step].tolist(),
        "speed_kmh": sig.speed_kmh[::step].tolist(),
        "angles_deg": {
            w: (a[::step] - red.offset_deg.get(w, 0.0)).tolist() for w, a in sig.angles_deg.items()
        },
        "holds": [
            {
                "index": h.index,
                "start_s": h.start_s,
                "end_s": h.end_s,
                "status": h.status,
                "windows_s": h.windows_s,
            }
            for h in red.holds
        ],
    }


def plot_reduction(sig: Signals, red: Reduction, path: str | Path) -> None:
    """Write the figure (PNG or SVG by the suffix)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    nh = len(red.holds)
    ncol = min(5, max(1, nh))
    nrow_z = int(math.ceil(nh / ncol))
    fig = plt.figure(figsize=(3.0 * ncol, 5.0 + 2.2 * nrow_z))
    gs = fig.add_gridspec(2 + nrow_z, ncol, height_ratios=[1.0, 1.4] + [1.0] * nrow_z)
    ax_v = fig.add_subplot(gs[0, :])
    ax_a = fig.add_subplot(gs[1, :], sharex=ax_v)
    step = max(1, sig.t.size // 20000)
    t = sig.t[::step]
    ax_v.plot(t, sig.speed_kmh[::step], color="k", lw=0.7)
    for w, a in sig.angles_deg.items():
        ax_a.plot(t, a[::step] - red.offset_deg.get(w, 0.0), lw=0.5, label=w)
    for h in red.holds:
        c = _COLORS.get(h.status, "0.5")
        for ax in (ax_v, ax_a):
            ax.axvspan(h.start_s, h.end_s, color=c, alpha=0.12, lw=0)
            for a, _ in h.windows_s:
                ax.axvline(a, color=c, lw=0.6, ls=":")
        top = float(np.max(sig.speed_kmh))
        ax_v.text(0.5 * (h.start_s + h.end_s), top, str(h.index), ha="center", fontsize=7)
    ax_v.set_ylabel("speed (km/h)")
    ax_a.set_ylabel("angle − offset (deg)")
    ax_a.set_xlabel("time (s)")
    ax_a.legend(fontsize=7, ncol=len(sig.angles_deg), loc="upper right")
    ax_v.set_title(
        f"{red.file.get('name', '')}: {nh} holds (green shimmy, blue decayed, orange not "
        f"settled; dotted: the two windows)",
        fontsize=9,
    )
    for k, h in enumerate(red.holds):
        ax = fig.add_subplot(gs[2 + k // ncol, k % ncol])
        lo = h.windows_s[0][0] if h.windows_s else h.start_s
        m = (sig.t >= lo) & (sig.t <= h.end_s)
        for w, a in sig.angles_deg.items():
            ax.plot(sig.t[m], a[m] - red.offset_deg.get(w, 0.0), lw=0.6)
            amp = h.amplitude_deg.get(w)
            if amp and h.status == "shimmy":
                ax.axhline(amp, color="0.3", lw=0.4, ls="--")
        for a, _ in h.windows_s[1:]:
            ax.axvline(a, color="0.4", lw=0.6, ls=":")
        f = "" if not h.frequency_hz else f", {h.frequency_hz:.3f} Hz"
        ax.set_title(
            f"{h.index}: {h.speed_kmh:.1f} km/h, kick {h.excitation_deg:.1f}°, {h.status}{f}",
            fontsize=7,
        )
        ax.tick_params(labelsize=6)
    fig.tight_layout()
    fig.savefig(str(path), dpi=110)
    plt.close(fig)
