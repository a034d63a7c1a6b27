"""The calibration's row families and which one takes each quantity.

:mod:`.orbit`: amplitude, period and frequency rows (periodic orbits reached by the
excitation); :mod:`.fold`: fold speeds (folds of cycles from the LPC system); :mod:`.protocol`:
the protocol-level quantities (read off the sweep protocol, no derivatives); :mod:`.swing`: the
max-swing rows as the peak of the stable branch (the smooth first stage of the two-stage fit);
:mod:`.decay`: the censored decays of measured holds (one-sided speed terms).
:mod:`.base`: the types they share.
"""

from __future__ import annotations

from .base import RowFamily
from .decay import DecayRows
from .fold import FoldRows
from .orbit import OrbitRows
from .protocol import ProtocolRows
from .swing import SwingRows

__all__ = [
    "FAMILIES",
    "DecayRows",
    "FoldRows",
    "OrbitRows",
    "ProtocolRows",
    "SwingRows",
    "family_table",
]

#: Every family, in the order a problem evaluates them: the fold rows' branch search at θ comes
#: before the swing rows, which reuse it.
FAMILIES: tuple[type[RowFamily], ...] = (OrbitRows, FoldRows, SwingRows, ProtocolRows, DecayRows)


def family_table(smooth_swing: bool = False) -> dict[str, type[RowFamily]]:
    """{quantity: the family that takes its rows}. ``max_swing_deg`` goes to
    :class:`SwingRows` with ``smooth_swing``, else to :class:`ProtocolRows`."""
    table = {
        q: fam for fam in (OrbitRows, FoldRows, ProtocolRows, DecayRows) for q in fam.QUANTITIES
    }
    if smooth_swing:
        table.update(dict.fromkeys(SwingRows.QUANTITIES, SwingRows))
    return table
