"""Regression pins: numbers recorded from the code, not derived independently.

They prove nothing about the physics; they notice a change. Each was taken from the reference
outputs recorded before the restructuring (``shimmy sweep --mu 0.8 --speeds 5:100:0.5
--excitations 2,10 --json``, the nominal dual-axle truck, the protocol of the optimizer's
verification) and is kept to the digits quoted there. What these numbers must satisfy
physically is checked elsewhere: tests/optimizer/test_optimizer_acceptance.py
(test_default_truck_facts: spec amplitudes, coexistence inside the continuation's) and
tests/dynamics/test_sweep.py. A deliberate change of the model or of the protocol updates them,
with the reason in the commit message.
"""

from __future__ import annotations

import pytest

from app.ranges import parse_range
from dynamics.sweep import run_sweep

pytestmark = pytest.mark.slow


def test_nominal_truck_sweep_at_mu_08_is_unchanged(dual):
    rep = run_sweep(dual, dual.param_set(), parse_range("5:100:0.5"), (2.0, 10.0), mu=0.8)
    assert rep.cases == 382 and not rep.failures
    assert rep.max_swing_deg["axle1"] == pytest.approx(4.9722, abs=1e-4)
    assert rep.max_swing_deg["axle2"] == pytest.approx(14.1943, abs=1e-4)
    pinned = [[11.0, 22.0], [61.5, 71.5]]
    assert rep.protocol_coexistence_kmh == {"axle1": pinned, "axle2": pinned}
