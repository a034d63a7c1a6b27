"""The one scaled-box type: the design space (unit coordinates), the uncertain box (centred) and
the fitted parameters (natural: ln p for a positive parameter) map their bounds where their
conventions say, invert exactly enough, and the derivative matches finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from optimizer.box import ScaledBox
from optimizer.calibration import build_fit_space
from optimizer.space import build_space
from optimizer.uncertainty import build_box


@pytest.fixture(scope="module")
def boxes(dual):
    ps = dual.param_set()
    return {
        "design": build_space(dual, ps),
        "uncertain": build_box(dual, ps, mu_range=(0.4, 0.8), uncertain={"M": (40.0, 65.0)}),
        "fit": build_fit_space(dual, ps, ["M", "c_l2"]),
    }


def test_each_space_is_a_scaled_box_with_its_convention(boxes):
    design, unc, fit = boxes["design"], boxes["uncertain"], boxes["fit"]
    assert all(isinstance(b, ScaledBox) for b in boxes.values())
    np.testing.assert_allclose(design.scaled_lo, 0.0, atol=1e-15)
    np.testing.assert_allclose(design.scaled_hi, 1.0, rtol=1e-15)
    np.testing.assert_allclose(unc.to_scaled(unc.corners()), [[-1, -1], [-1, 1], [1, -1], [1, 1]])
    corners = unc.to_scaled(unc.corners())
    np.testing.assert_allclose(np.linalg.norm(corners, axis=1), unc.required_distance)
    assert unc.required_distance == pytest.approx(math.sqrt(2))
    # both fitted parameters are positive: θ = ln p
    np.testing.assert_allclose(fit.scaled_lo, np.log(fit.lo))
    np.testing.assert_allclose(fit.scaled_start, np.log(fit.start))


@pytest.mark.parametrize("name", ["design", "uncertain", "fit"])
def test_maps_invert_and_the_derivative_is_the_slope(boxes, name):
    box = boxes[name]
    rng = np.random.default_rng(3)
    x = rng.uniform(box.lo, box.hi, (20, box.dim))
    np.testing.assert_allclose(box.from_scaled(box.to_scaled(x)), x, rtol=1e-12)
    z = box.to_scaled(box.centre)
    h = 1e-6
    for i in range(box.dim):
        dz = np.zeros(box.dim)
        dz[i] = h
        slope = (box.from_scaled(z + dz) - box.from_scaled(z - dz))[i] / (2 * h)
        assert box.derivative(z)[i] == pytest.approx(slope, rel=1e-6)
