"""Angle wrapping and circular means (magnav.estimation.angles)."""

import numpy as np
import pytest

from magnav.estimation.angles import circular_mean, wrap_angle


def test_wrap_angle_half_open_interval():
    a = np.array([np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 0.1, 2 * np.pi + 0.1])
    np.testing.assert_allclose(wrap_angle(a), [np.pi, np.pi, np.pi, np.pi, 0.1, 0.1],
                               atol=1e-12)
    assert circular_mean([np.pi - 0.1, -np.pi + 0.1]) == pytest.approx(np.pi)
