"""Calibration row families: every quantity has exactly one family, and a problem's families,
their order and its derivative-free flag follow from the rows it holds (no simulation)."""

from __future__ import annotations

import pytest

from optimizer.calibration import QUANTITIES, build_fit_space, parse_rows
from optimizer.calibration.residuals import Problem
from optimizer.calibration.rows import (
    FAMILIES,
    FoldRows,
    OrbitRows,
    ProtocolRows,
    SwingRows,
    family_table,
)

ROWS = [
    dict(
        quantity="amplitude_deg",
        speed_kmh=40,
        excitation_deg=10,
        wheel="theta1",
        value=5.0,
        sigma=0.1,
    ),
    dict(quantity="fold_kmh", value=60.0, sigma=0.5),
    dict(quantity="max_swing_deg", axle="axle1", value=8.0, sigma=0.2),
    dict(quantity="period_s", speed_kmh=40, value=0.2, sigma=0.01),
]


@pytest.mark.parametrize("smooth", [False, True])
def test_every_quantity_has_one_family_that_declares_it(smooth):
    table = family_table(smooth)
    assert set(table) == set(QUANTITIES)
    for quantity, fam in table.items():
        assert quantity in fam.QUANTITIES and fam in FAMILIES


def test_smooth_swing_moves_only_the_max_swing_rows():
    protocol, smooth = family_table(False), family_table(True)
    moved = {q for q in QUANTITIES if protocol[q] is not smooth[q]}
    assert moved == {"max_swing_deg"}
    assert (protocol["max_swing_deg"], smooth["max_swing_deg"]) == (ProtocolRows, SwingRows)
    assert SwingRows.EXACT_JACOBIAN and not ProtocolRows.EXACT_JACOBIAN


@pytest.mark.parametrize(
    ("smooth", "families", "derivative_free"),
    [
        (False, [OrbitRows, FoldRows, ProtocolRows], True),
        (True, [OrbitRows, FoldRows, SwingRows], False),
    ],
)
def test_problem_groups_rows_by_family_in_evaluation_order(dual, smooth, families, derivative_free):
    ps = dual.param_set()
    data = parse_rows(ROWS, dual)
    problem = Problem(dual, ps, data, build_fit_space(dual, ps, ["M"]), smooth_swing=smooth)
    assert [type(f) for f in problem.families] == families
    positions = {type(f): f.positions for f in problem.families}
    assert positions[OrbitRows] == [0, 3] and positions[FoldRows] == [1]
    assert positions[families[-1]] == [2]
    assert problem.derivative_free is derivative_free
