"""Upward continuation (magnav.maps.continuation) against the closed-form field of a dipole."""

import numpy as np
import pytest

from magnav.maps.continuation import upward_continue
from magnav.maps.grid import GridMap, MaskedGridMap

INC, DEC = 60.0, 5.0  # inducing field [deg]
DEPTH = 1000.0        # dipole 1 km below z = 0 [m]
X = np.arange(-20000.0, 20000.1, 200.0)
Y = np.arange(-15000.0, 15000.1, 200.0)
XX, YY = np.meshgrid(X, Y)
# away from the edges: the inner half of each axis
INNER = (np.abs(XX) <= 10000.0) & (np.abs(YY) <= 7500.0)


def _tfa(h):
    """Closed-form total-field anomaly [nT] of the dipole on the grid at height h [m]
    (harmonica's point-dipole forward model projected on the inducing direction)."""
    hm = pytest.importorskip("harmonica")
    moment = np.array(hm.magnetic_angles_to_vec(1e10, INC, DEC)).reshape(3, 1)  # [A m^2]
    b = hm.dipole_magnetic((XX, YY, np.full_like(XX, h)), ([0.0], [0.0], [-DEPTH]), moment,
                           field="b")
    return hm.total_field_anomaly(b, INC, DEC)


@pytest.mark.parametrize("h1, dz", [(0.0, 300.0), (300.0, 1000.0)])
def test_continued_dipole_matches_the_closed_form_at_the_new_height(h1, dz):
    field = GridMap(X, Y, 50_000.0 + _tfa(h1))
    ref = 50_000.0 + _tfa(h1 + dz)
    peak = np.max(np.abs(ref - 50_000.0))
    up = upward_continue(field, dz)
    err = np.abs(up.values - ref)[INNER]
    # within 1 % of the peak anomaly at h1 + dz, inside; measured: 6e-6 and 1e-4 of the peak
    assert err.max() < 0.01 * peak
    # the test is not vacuous: the map at h1 is far from the field at h1 + dz
    assert np.abs(field.values - ref)[INNER].max() > 0.2 * peak
    # a filter with the wrong sign or a missing factor 2 pi in k fails by far
    assert up.shape == field.shape and np.array_equal(up.x, field.x)
    assert up.method == field.method and up.outside == field.outside


def test_zero_dz_is_a_copy_and_a_constant_field_stays_constant():
    field = GridMap(X[:20], Y[:15], 48_000.0 + XX[:15, :20] * 1e-3)
    same = upward_continue(field, 0)
    assert same is not field and np.array_equal(same.values, field.values)
    flat = GridMap(X[:20], Y[:15], np.full((15, 20), 51_234.5))
    np.testing.assert_allclose(upward_continue(flat, 500.0).values, 51_234.5, rtol=0, atol=1e-8)


@pytest.mark.parametrize("dz, err, match", [(-1.0, ValueError, "dz must be >= 0"),
                                            (np.nan, ValueError, "dz must be finite"),
                                            (np.inf, ValueError, "dz must be finite"),
                                            ("100", TypeError, "dz must be a real number"),
                                            (True, TypeError, "dz must be a real number"),
                                            ([1.0], TypeError, "dz must be a real number")])
def test_bad_dz_is_refused_by_name(dz, err, match):
    field = GridMap([0.0, 1.0, 2.0], [0.0, 1.0], np.zeros((2, 3)))
    with pytest.raises(err, match=match):
        upward_continue(field, dz)


def test_masked_maps_and_non_maps_are_refused():
    values = np.arange(12.0).reshape(3, 4)
    mask = np.zeros((3, 4), dtype=bool)
    mask[0, 0] = True
    with pytest.raises(ValueError, match="1 masked node"):
        upward_continue(MaskedGridMap(np.arange(4.0), np.arange(3.0), values, mask), 10.0)
    with pytest.raises(TypeError, match="field must be a GridMap"):
        upward_continue(values, 10.0)


class _AltitudeMap(GridMap):
    """A GridMap subclass (its kind must be kept) with an ``altitude`` (GridMap's argument)."""


def test_altitude_is_raised_by_dz_and_the_map_kind_kept():
    field = _AltitudeMap(X[:20], Y[:15], 100.0 * np.sin(XX[:15, :20] / 900.0), altitude=305.0,
                         method="cubic", outside="nan")
    up = upward_continue(field, 295.0)
    assert isinstance(up, _AltitudeMap) and up.altitude == 600.0
    assert up.method == "cubic" and up.outside == "nan"
