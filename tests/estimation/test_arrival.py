"""Arrival probabilities and credible disks (magnav.estimation.arrival): the particle sums by
hand, the Gaussian disk probability against its isotropic closed form, an independent
quadrature and Monte Carlo, batched shapes, refused covariances, and its inverse."""

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, quad
from scipy.special import erf

from magnav.estimation.arrival import (
    credible_level,
    disk_probability,
    disk_radius,
    goal_probability,
)

# ------------------------------------------------------------------ particle sets by hand
GOAL = (2.0, 1.0)
#: Four particles at distances 0.125, 0.5, 0.1875 and exactly 0.25 from GOAL (binary fractions,
#: so that the one on the circle is exactly on it; the heading is irrelevant).
PARTICLES = np.array([[2.125, 1.0, 3.0], [2.0, 1.5, -3.0], [1.8125, 1.0, 0.0],
                      [2.0, 0.75, 1.0]])
WEIGHTS = np.array([0.1, 0.2, 0.3, 0.4])


def test_goal_probability_is_the_weight_inside_the_open_disk():
    # inside 0.25 m: the first (0.125) and the third (0.1875); the fourth lies on the circle
    # (not inside, as StopRule.within), the second outside
    assert math.hypot(*(PARTICLES[3, :2] - GOAL)) == 0.25
    assert goal_probability(PARTICLES, WEIGHTS, GOAL, 0.25) == pytest.approx(0.1 + 0.3,
                                                                             abs=1e-15)
    assert goal_probability(PARTICLES, WEIGHTS, GOAL, 0.250001) == pytest.approx(0.8,
                                                                                abs=1e-15)
    assert goal_probability(PARTICLES, WEIGHTS, GOAL, 0.6) == pytest.approx(1.0, abs=1e-15)
    assert goal_probability(PARTICLES, WEIGHTS, GOAL, 0.1) == 0.0
    # the heading plays no part; the goal may carry a heading too
    moved = PARTICLES.copy()
    moved[:, 2] += 1.0
    assert goal_probability(moved, WEIGHTS, (*GOAL, 9.0), 0.25) == pytest.approx(0.4)


def test_goal_probability_uses_the_weights_not_the_count():
    w = np.array([0.7, 0.1, 0.1, 0.1])
    assert goal_probability(PARTICLES, w, GOAL, 0.2) == pytest.approx(0.8)
    assert isinstance(goal_probability(PARTICLES, w, GOAL, 0.2), float)


def test_credible_level_is_the_weight_strictly_closer_to_the_centre():
    centre = np.array([1.0, 1.0])
    # particle distances from the centre: 0.05, 0.11, 0.13, 0.3
    p = np.array([[1.05, 1.0, 0.0], [1.0, 0.89, 0.0], [0.87, 1.0, 0.0], [1.0, 1.3, 0.0]])
    w = np.array([0.1, 0.2, 0.3, 0.4])
    assert credible_level(p, w, centre, (1.12, 1.0)) == pytest.approx(0.3)   # 0.12 m
    assert credible_level(p, w, centre, (1.0, 0.86)) == pytest.approx(0.6)   # 0.14 m
    assert credible_level(p, w, centre, centre) == 0.0  # the estimate itself
    assert credible_level(p, w, centre, (4.0, 4.0)) == pytest.approx(1.0)
    # only the distance counts, not the direction of the point
    assert credible_level(p, w, centre, (1.0, 1.12)) == credible_level(p, w, centre,
                                                                         (0.88, 1.0))


def test_credible_level_of_a_calibrated_belief_is_uniform():
    """The truth drawn from the belief itself: its level is uniform on [0, 1], so the 50 / 90
    / 95 % disks cover it at their levels."""
    rng = np.random.default_rng(3)
    n, m = 400, 600
    levels = []
    for _ in range(m):
        p = np.column_stack([rng.normal(0.0, 0.1, n), rng.normal(0.0, 0.05, n), np.zeros(n)])
        w = rng.dirichlet(np.full(n, 50.0))
        i = rng.choice(n, p=w)  # the truth is one draw of the weighted set
        levels.append(credible_level(p, w, np.average(p[:, :2], axis=0, weights=w), p[i, :2]))
    levels = np.array(levels)
    for c in (0.5, 0.9, 0.95):
        se = math.sqrt(c * (1 - c) / m)
        assert abs(np.mean(levels <= c) - c) < 4.5 * se + 1.0 / n


# ------------------------------------------------------------------ the Gaussian disk
@pytest.mark.parametrize("ratio", [0.02, 0.3, 1.0, 1.5, 3.0, 6.0, 12.0])
def test_isotropic_disk_probability_is_the_closed_form(ratio):
    s = 0.07
    r = ratio * s
    want = -math.expm1(-r * r / (2.0 * s * s))
    assert abs(disk_probability(np.eye(2) * s * s, r) - want) < 1e-12


def _reference(lam1, lam2, r):
    """P(lam1 z1^2 + lam2 z2^2 < r^2) by adaptive quadrature (scipy's QUADPACK) over the angle
    of z1 = a sin(t), split where the erf rises, so that it resolves the steep rise of a thin
    covariance (independent of the module's fixed Gauss-Legendre rule)."""
    a, b = r / math.sqrt(lam1), r / math.sqrt(2.0 * lam2)

    def f(t):
        return math.exp(-0.5 * (a * math.sin(t)) ** 2) * erf(b * math.cos(t)) * a * math.cos(t)

    cuts = sorted({math.acos(min(1.0, k / b)) for k in (0.25, 0.5, 1, 2, 4, 8)} - {0.0})
    edges = [0.0, *cuts, math.pi / 2]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IntegrationWarning)  # at the rounding floor
        total = sum(quad(f, lo, hi, epsabs=1e-16, epsrel=1e-14, limit=200)[0]
                    for lo, hi in zip(edges[:-1], edges[1:], strict=True))
    return 2.0 * total / math.sqrt(2.0 * math.pi)


def test_the_reference_quadrature_against_the_closed_form_and_the_thin_limit():
    assert _reference(1.0, 1.0, 1.3) == pytest.approx(-math.expm1(-1.3 ** 2 / 2), abs=1e-14)
    # lam2 -> 0: P(|z1| < a) - 2 phi(a) lam2 / (2 a) + O(lam2^2)
    a, lam2 = 0.5, 1e-6
    thin = math.erf(a / math.sqrt(2)) - 2 * math.exp(-a * a / 2) / math.sqrt(2 * math.pi) * (
        lam2 / (2 * a))
    assert _reference(1.0, lam2, a) == pytest.approx(thin, abs=1e-11)


def _rotated(lam1, lam2, angle):
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return rot @ np.diag([lam1, lam2]) @ rot.T


@pytest.mark.parametrize("axes", [1.0, 1.5, 4.0, 10.0, 31.6])
@pytest.mark.parametrize("a", [0.05, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0])
def test_anisotropic_disk_probability_against_quadrature(axes, a):
    """Variance ratios lam1 / lam2 up to 1000 (the docstring's 1e-12), any orientation (the
    probability is rotation invariant); a = r / sqrt(lam1)."""
    lam1 = 0.01
    lam2, r = lam1 / axes ** 2, a * math.sqrt(lam1)
    want = _reference(lam1, lam2, r)
    for angle in (0.0, 0.4, math.pi / 2, 2.0):
        assert abs(disk_probability(_rotated(lam1, lam2, angle), r) - want) < 1e-12


@pytest.mark.parametrize("a", [0.05, 0.5, 2.0, 5.0])
def test_very_thin_covariances_stay_accurate(a):
    """Standard deviations in a ratio of 1000 (variance 1e6): within 1e-7 (measured: 5e-8;
    the rule's 64 + 16 ceil(a) nodes do not resolve the erf's rise to 1e-12 there)."""
    lam2, r = 1e-6, a
    assert abs(disk_probability(np.diag([1.0, lam2]), r) - _reference(1.0, lam2, r)) < 1e-7


def test_anisotropic_disk_probability_against_monte_carlo():
    rng = np.random.default_rng(7)
    n = 400_000
    for cov in (np.array([[0.02, 0.012], [0.012, 0.01]]), _rotated(0.05, 0.002, 1.1),
                np.array([[0.003, -0.001], [-0.001, 0.0015]])):
        e = rng.multivariate_normal(np.zeros(2), cov, n)
        mc = np.mean(np.hypot(e[:, 0], e[:, 1]) < 0.15)
        p = disk_probability(cov, 0.15)
        assert abs(p - mc) < 4.5 * math.sqrt(p * (1 - p) / n)


def test_batched_shapes_and_the_position_block_of_a_pose_covariance():
    covs = np.stack([_rotated(0.01 * (i + 1), 0.004, 0.3 * i) for i in range(6)])
    one = np.array([disk_probability(c, 0.15) for c in covs])
    got = disk_probability(covs, 0.15)
    assert isinstance(got, np.ndarray) and got.shape == (6,)
    np.testing.assert_allclose(got, one, rtol=0, atol=1e-14)
    grid = disk_probability(covs.reshape(2, 3, 2, 2), 0.15)
    assert grid.shape == (2, 3)
    np.testing.assert_allclose(grid.ravel(), one, rtol=0, atol=1e-14)
    # a (3, 3) pose covariance: only its position block counts (the heading does not)
    pose = np.zeros((6, 3, 3))
    pose[:, :2, :2] = covs
    pose[:, 2, 2] = 5.0
    pose[:, 0, 2] = pose[:, 2, 0] = 0.01
    np.testing.assert_allclose(disk_probability(pose, 0.15), one, rtol=0, atol=1e-14)
    assert isinstance(disk_probability(covs[0], 0.15), float)


def test_probability_grows_with_the_radius_and_stays_a_probability():
    cov = _rotated(0.02, 0.001, 0.7)
    radii = np.linspace(0.001, 2.0, 60)
    p = np.array([disk_probability(cov, r) for r in radii])
    assert p[0] > 0 and p[-1] <= 1.0 and p[-1] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diff(p) > -1e-13)  # rounding noise only, once at 1
    rising = p[1:] < 1.0 - 1e-9
    assert np.all(np.diff(p)[rising] > 0)


@pytest.mark.parametrize("cov", [
    np.array([[1.0, 2.0], [2.0, 1.0]]),   # indefinite
    np.zeros((2, 2)),                      # collapsed
    np.array([[1.0, 1.0], [1.0, 1.0]]),   # singular
    -np.eye(2),                            # negative
    np.array([[np.nan, 0.0], [0.0, 1.0]]),
    np.stack([np.eye(2), np.array([[1.0, 0.0], [0.0, 0.0]])]),  # one bad in a batch
])
def test_refuses_a_covariance_that_is_not_positive_definite(cov):
    with pytest.raises(ValueError, match="positive definite"):
        disk_probability(cov, 0.15)


@pytest.mark.parametrize("radius", [0.0, -0.1, float("nan")])
def test_refuses_a_radius_that_is_not_positive(radius):
    with pytest.raises(ValueError, match="radius"):
        disk_probability(np.eye(2), radius)


@pytest.mark.parametrize("level", [0.05, 0.5, 0.9, 0.95, 0.999])
def test_disk_radius_inverts_disk_probability(level):
    s = 0.08
    # isotropic: r = s sqrt(-2 ln(1 - level))
    assert disk_radius(np.eye(2) * s * s, level) == pytest.approx(
        s * math.sqrt(-2.0 * math.log1p(-level)), rel=1e-10)
    cov = _rotated(0.03, 0.0005, 0.9)
    r = disk_radius(cov, level)
    assert disk_probability(cov, r) == pytest.approx(level, abs=1e-10)
    # the position block of a pose covariance
    pose = np.eye(3)
    pose[:2, :2] = cov
    assert disk_radius(pose, level) == pytest.approx(r, rel=1e-12)


@pytest.mark.parametrize("level", [0.0, 1.0, -0.5, 1.5])
def test_disk_radius_refuses_a_level_outside_0_1(level):
    with pytest.raises(ValueError, match="level"):
        disk_radius(np.eye(2), level)
