"""Figure of a tyre file: its full MF lateral force against slip beside the reduced curve."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..units import DEG
from .reduction import ReducedTyre, mf_lateral_force
from .tir import TirFile

__all__ = ["plot_tyre", "tyre_figure"]


def plot_tyre(tir: TirFile, red: ReducedTyre, path: str | Path, span_deg: float = 10.0) -> Path:
    """:func:`tyre_figure` written to ``path`` (PNG or SVG by extension)."""
    import matplotlib.pyplot as plt

    fig = tyre_figure(tir, red, span_deg)
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def tyre_figure(tir: TirFile, red: ReducedTyre, span_deg: float = 10.0):
    """Lateral force (kN) vs slip (±span_deg) at the reduction's load: the file's full MF
    (shifts, PEY3) and the reduced law the model uses (μ = 1); a matplotlib Figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    deg = np.linspace(-span_deg, span_deg, 401)
    full = mf_lateral_force(tir, deg * DEG, red.fz) / 1000.0
    reduced = red.force(deg * DEG) / 1000.0
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(deg, full, lw=1.6, label=f"{red.formulation} file (shifts, PEY3 included)")
    ax.plot(deg, reduced, lw=1.2, ls="--", label="reduced: the model's law (μ = 1)")
    ax.axhline(0, color="0.6", lw=0.6)
    ax.axvline(0, color="0.6", lw=0.6)
    ax.set_xlabel("slip angle α (deg)")
    ax.set_ylabel("lateral force Fy (kN)")
    ax.set_title(f"{red.source}: Fz = {red.fz:.0f} N (FNOMIN {red.fnomin:.0f} N)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
