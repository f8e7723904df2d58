"""Masked maps (magnav.maps.masked): NaN nodes, and queries in masked cells."""

import numpy as np
import pytest

from magnav.maps.grid import GridMap, MaskedGridMap

X, Y = np.arange(5.0), np.arange(4.0)
VALUES = 10.0 * Y[:, None] + X[None, :]  # b = x + 10 y: exact for bilinear
MASK = np.zeros((4, 5), dtype=bool)
MASK[3, 4] = True  # the north-east corner node


def _map(outside="raise", method="linear"):
    v = VALUES.copy()
    v[MASK] = np.nan
    return MaskedGridMap(X, Y, v, MASK, distance=np.zeros((4, 5)), max_distance=2.0,
                         method=method, outside=outside)


def test_values_are_nan_at_masked_nodes_and_filled_by_the_nearest_unmasked_node():
    m = _map()
    assert isinstance(m, GridMap)
    assert np.isnan(m.values[3, 4]) and np.array_equal(m.values[~MASK], VALUES[~MASK])
    # nearest unmasked nodes of (4, 3) are (3, 3) and (4, 2): the fill is one of them
    assert m.filled_values[3, 4] in (VALUES[3, 3], VALUES[2, 4])
    assert not m.values.flags.writeable and not m.mask.flags.writeable
    assert "masked=1 of 20 nodes" in repr(m) and repr(m).startswith("MaskedGridMap(")


def test_queries_in_unmasked_cells_are_the_plain_map():
    m, plain = _map(), GridMap(X, Y, VALUES)
    px, py = np.array([0.5, 2.25, 3.0, 4.0]), np.array([0.5, 1.75, 2.0, 0.0])
    np.testing.assert_array_equal(m(px, py), plain(px, py))  # (3, 2): a node beside the mask
    px, py = px[[0, 1, 3]], py[[0, 1, 3]]
    for a, b in zip(m.gradient(px, py), plain.gradient(px, py), strict=True):
        np.testing.assert_array_equal(a, b)


def test_masked_cells_follow_the_outside_mode():
    with pytest.raises(ValueError, match=r"\(3.5, 2.5\) \[index 1\] is in a masked cell"):
        _map()(np.array([0.5, 3.5]), np.array([0.5, 2.5]))
    with pytest.raises(ValueError, match="masked cell"):
        _map().gradient(3.0, 2.0)  # the node's gradient uses its cell's masked corner
    assert _map("nan")(4.0, 2.5) != _map("nan")(4.0, 2.5)  # on the edge to the masked node
    v = _map("nan")(np.array([0.5, 3.5]), np.array([0.5, 2.5]))
    assert v[0] == pytest.approx(5.5) and np.isnan(v[1])
    gx, gy = _map("nan").gradient(3.5, 2.5)
    assert np.isnan(gx) and np.isnan(gy)
    # "nearest": the filled grid (the nearest unmasked node's value at the masked corner)
    assert np.isfinite(_map("nearest")(3.5, 2.5))
    # outside the rectangle the usual rule still applies
    with pytest.raises(ValueError, match="outside the map"):
        _map()(9.0, 0.0)


def test_evaluate_clamped_reports_masked_cells_as_off_the_map():
    values, inside = _map().evaluate_clamped(np.array([0.5, 3.5, 9.0]), np.array([0.5, 2.5, 0]))
    np.testing.assert_array_equal(inside, [True, False, False])
    assert np.all(np.isfinite(values))


def test_cubic_masked_map_and_gradient_magnitude():
    m = _map("nan", method="cubic")
    assert float(m(1.0, 1.0)) == pytest.approx(11.0)
    assert np.isnan(m(3.5, 2.5))
    g = _map().gradient_magnitude()
    assert isinstance(g, MaskedGridMap) and np.array_equal(g.mask, MASK)


@pytest.mark.parametrize("mask, values, err, match", [
    (MASK.astype(int), VALUES, TypeError, "mask must be a boolean"),
    (MASK[:, :4], VALUES, ValueError, "mask has shape"),
    (np.ones((4, 5), dtype=bool), VALUES, ValueError, "every node"),
    (MASK, np.where(MASK, 0.0, np.nan), ValueError, "19 NaN/inf entries at unmasked"),
])
def test_bad_masks_are_refused(mask, values, err, match):
    with pytest.raises(err, match=match):
        MaskedGridMap(X, Y, values, mask)
    with pytest.raises(ValueError, match="distance has shape"):
        MaskedGridMap(X, Y, VALUES, MASK, distance=np.zeros(3))
