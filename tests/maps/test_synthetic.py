"""The paper's synthetic map (magnav.maps.synthetic.gaussian_peak_map)."""

import numpy as np
import pytest

from magnav.maps.synthetic import gaussian_peak_map
from magnav.params import PAPER_GOAL, PAPER_PEAK, PAPER_START


def test_gaussian_peak_map_defaults():
    m = gaussian_peak_map()
    assert m.extent == (0.0, 6.0, 0.0, 4.5)
    assert m.shape == (91, 121)
    assert m.dx == pytest.approx(0.05)
    assert m.contains(*PAPER_START) and m.contains(*PAPER_GOAL)
    assert m(*PAPER_PEAK) == pytest.approx(26000.0)
    assert m(*PAPER_START) == pytest.approx(
        25000 + 1000 * np.exp(-((0.5 - 3) ** 2 + (2.25 - 0.75) ** 2) / 2))
    assert m.values.max() == pytest.approx(26000.0)
    assert m.values.min() > 25000.0
    # on a node the linear gradient is the one-sided difference over the cell right of / above it
    gx, gy = m.gradient(3.0, 0.75)
    assert gx == pytest.approx((m(3.05, 0.75) - m(3.0, 0.75)) / 0.05, rel=1e-9)
    assert gy == pytest.approx((m(3.0, 0.8) - m(3.0, 0.75)) / 0.05, rel=1e-9)
    gx, gy = gaussian_peak_map(method="cubic").gradient(3.0, 0.75)
    assert abs(gx) < 0.5 and abs(gy) < 0.5  # flat at the top of the bump


def test_gaussian_peak_map_variant_and_errors():
    m = gaussian_peak_map(amplitude=25000.0, sigma=0.5, method="cubic")
    assert m(*PAPER_PEAK) == pytest.approx(50000.0)
    with pytest.raises(ValueError, match="whole number"):
        gaussian_peak_map(resolution=0.07)
    with pytest.raises(ValueError, match="sigma"):
        gaussian_peak_map(sigma=0.0)
