"""The roadmap's belief lattice (magnav.planning.lattice): the 16-neighbour edges, each edge's
two covariance transfers against the recursion driven step by step, the search's lengths and
paths, the edge cost's refusal of negative costs."""

import math

import numpy as np
import pytest

from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.gaussian import apply_transfer, map_gradient, propagate
from magnav.planning.lattice import NEIGHBOURS, BeliefLattice

STD = np.array([0.01, 0.01, math.radians(0.15)])
P0 = np.diag([0.01, 0.01, math.radians(5.0) ** 2])
X = np.linspace(0.0, 6.0, 61)
Y = np.linspace(0.0, 4.5, 46)
FLAT = GridMap(X, Y, np.full((Y.size, X.size), 25000.0))


def _lattice(field, xs=None, ys=None, spacing=0.25):
    xs = np.arange(0.25, 5.8, spacing) if xs is None else xs
    ys = np.arange(0.25, 4.3, spacing) if ys is None else ys
    return BeliefLattice(field, xs, ys, spacing=spacing, v=0.2, dt=0.1, motion_std=STD,
                         sigma=150.0, logdet_floor=float(np.log(STD[0] ** 2 * STD[1] ** 2)),
                         band=2.0)


def test_the_16_neighbourhood():
    assert len(NEIGHBOURS) == len(set(NEIGHBOURS)) == 16
    assert {abs(di) + abs(dj) for di, dj in NEIGHBOURS} == {1, 2, 3}
    # knight moves bend the path by atan(1/2) = 26.6 deg
    angles = sorted({round(math.degrees(math.atan2(dj, di)) % 360, 1) for di, dj in NEIGHBOURS})
    gaps = np.diff(angles + [angles[0] + 360])
    assert len(angles) == 16 and set(np.round(gaps, 1)) == {18.4, 26.6}


def test_edges_of_a_small_lattice_by_hand():
    lat = _lattice(FLAT, xs=np.array([1.0, 1.25, 1.5, 1.75]), ys=np.array([2.0, 2.25, 2.5]))
    e = lat.edges
    nx, ny = 4, 3
    want = {(i * ny + j, (i + di) * ny + j + dj) for i in range(nx) for j in range(ny)
            for di, dj in NEIGHBOURS if 0 <= i + di < nx and 0 <= j + dj < ny}
    src = np.repeat(np.arange(nx * ny), np.diff(e["starts"]))
    assert set(zip(src.tolist(), e["dst"].tolist(), strict=True)) == want
    assert len(e["dst"]) == len(want)
    d = lat.xy[e["dst"]] - lat.xy[src]
    np.testing.assert_allclose(e["len"], np.hypot(d[:, 0], d[:, 1]))
    np.testing.assert_allclose(e["dur"], np.maximum(2, np.rint(e["len"] / 0.02)) * 0.1)
    assert lat.nearest(np.array([1.3, 2.4])) == 1 * ny + 2  # (1.25, 2.5)


def test_an_edge_transfer_is_the_recursion_along_the_edge():
    field = gaussian_peak_map(resolution=0.1)
    lat = _lattice(field)
    p0 = np.array([[2.0, 2.0], [2.5, 1.75], [3.0, 2.25]])
    p1 = np.array([[2.5, 2.25], [2.75, 2.25], [3.0, 2.0]])
    psi, dur, length = lat.edge_transfers(p0, p1)
    P1 = apply_transfer(psi[:, 1], apply_transfer(psi[:, 0], np.broadcast_to(P0, (3, 3, 3))))
    for i in range(3):
        d = p1[i] - p0[i]
        k = int(round(dur[i] / 0.1))
        assert k == max(2, int(np.rint(length[i] / 0.02)))
        frac = np.arange(1, k + 1) / k
        gx, gy = map_gradient(field, p0[i, 0] + frac * d[0], p0[i, 1] + frac * d[1])
        th = np.full((1, k), math.atan2(d[1], d[0]))
        _, ref = propagate(P0, th, np.stack([gx, gy], -1)[None], v=0.2, dt=0.1,
                           motion_std=STD, sigma=150.0)
        np.testing.assert_allclose(P1[i], ref[0], rtol=1e-8, atol=1e-14)


def test_search_lengths_and_paths_on_a_flat_map():
    """lam = 0 on a flat map: the cost is the length; each node's path adds up to it."""
    lat = _lattice(FLAT)
    start = np.array([0.5, 2.25])
    cost, cov, parent, dist = lat.labels(start, P0, 0.0)
    reached = np.isfinite(dist)
    assert reached.all()
    np.testing.assert_allclose(cost, dist, rtol=1e-12)
    xy = lat.xy
    for node in (lat.nearest(np.array([5.5, 2.25])), lat.nearest(np.array([3.0, 4.0])),
                 lat.nearest(np.array([1.0, 0.25]))):
        nodes = lat.nodes_to(parent, node)
        assert nodes[-1] == node and parent[nodes[0]] == -2  # from the start's edges
        pts = np.vstack([start, xy[nodes]])
        assert dist[node] == pytest.approx(np.hypot(*np.diff(pts, axis=0).T).sum())
        # no shorter than the straight line, and close to it on the 16-neighbour lattice
        straight = math.hypot(*(xy[node] - start))
        assert straight - 1e-9 <= dist[node] <= 1.06 * straight + 0.25
    # the covariance grows along the way on a flat map (no information)
    far, near = lat.nearest(np.array([5.5, 2.25])), lat.nearest(np.array([1.0, 2.25]))
    assert np.linalg.det(cov[far, :2, :2]) > np.linalg.det(cov[near, :2, :2])


def test_a_search_towards_a_goal_node_agrees_with_the_full_labelling_there():
    lat = _lattice(FLAT)
    start = np.array([0.5, 2.25])
    goal = lat.nearest(np.array([4.0, 3.0]))
    cost_all, *_ = lat.labels(start, P0, 0.0)
    cost_goal, _, parent, _ = lat.labels(start, P0, 0.0, goal)
    assert cost_goal[goal] == pytest.approx(cost_all[goal])
    assert np.isinf(cost_goal).any()  # A* stops before labelling every node


def test_edge_costs_must_be_non_negative_and_finite():
    lat = _lattice(FLAT)
    f = lat.logdet_floor
    ok = lat.cost(np.array([f + 1.0]), np.array([f]), np.array([f - 1.0]), np.array([1.0]),
                  np.array([0.2]), 0.5)
    assert ok[0] == pytest.approx(0.2 + 0.5 * 0.2 * 1.0 / 6.0 * 1.0)
    with pytest.raises(ValueError, match="non-negative and finite"):
        lat.cost(np.array([f]), np.array([f]), np.array([np.nan]), np.array([1.0]),
                 np.array([0.2]), 0.5)
    with pytest.raises(ValueError, match="non-negative and finite"):
        lat.cost(np.array([f]), np.array([f]), np.array([f]), np.array([1.0]),
                 np.array([-0.2]), 0.5)
