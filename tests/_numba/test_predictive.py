"""Compiled (numba) kernels against the numpy reference and the exact N x N sums.

The first run in a fresh numba cache compiles every kernel (about 30 s on the 2-core machine;
``magnav._numba.jit.warmup()`` reports it); later runs load the cache.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from magnav._numba import eer as compiled_eer
from magnav._numba import predictive as compiled
from magnav.estimation import predictive as kernels
from magnav.estimation.models import MeasurementModel, MotionModel
from magnav.estimation.particle_filter import ParticleFilter
from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.eer import EERPlanner
from magnav.sim.episode import run_episode

FIELD = gaussian_peak_map()
MOTION = MotionModel()


def _cloud(n, seed=0, center=(0.5, 2.25, 0.0), std=(0.1, 0.1, 0.0873)):
    rng = np.random.default_rng(seed)
    x_old = np.asarray(center) + rng.standard_normal((n, 3)) * std
    x_old[:, 2] = np.pi - np.mod(np.pi - x_old[:, 2], 2 * np.pi)
    x_new = MOTION.sample(x_old, 0.2, math.radians(5.0), rng)
    lw = np.log(rng.dirichlet(np.full(n, 2.0)))
    ll = MeasurementModel().log_likelihood(25000.0 + 150.0 * rng.standard_normal(), FIELD,
                                           x_new[:, 0], x_new[:, 1])
    return x_new, x_old, lw, ll


def test_fast_exp_matches_numpy():
    x = np.concatenate([np.linspace(-700.0, 0.0, 20001), -np.logspace(-12, 2.8, 500), [0.0]])
    rel = np.abs(compiled.fast_exp(x) / np.exp(x) - 1.0)
    assert rel.max() < 4e-13  # degree-10 Taylor: (ln 2 / 2)^11 / 11! = 2.2e-13 (degree 9: 7e-12)


def test_backend_is_validated():
    with pytest.raises(ValueError, match="backend"):
        ParticleFilter(FIELD, rng=np.random.default_rng(0), backend="cuda")
    with pytest.raises(ValueError, match="backend"):
        EERPlanner(FIELD, backend="jax")


def test_auto_backend_is_numba_on_bilinear_maps_only():
    cubic = GridMap(FIELD.x, FIELD.y, FIELD.values, method="cubic")
    for field, want in ((FIELD, "numba"), (cubic, "numpy")):
        pf = ParticleFilter(field, rng=np.random.default_rng(0), backend="auto")
        assert pf.backend == want and EERPlanner(field, backend="auto").backend == want


@pytest.mark.parametrize("center", [(0.5, 2.25, 0.0), (3.0, 1.0, np.pi - 0.01)])
def test_entropy_against_exact_sum(center):
    kw = {"motion": MOTION, "v": 0.2, "omega": math.radians(5.0)}
    for n, seed in ((300, 1), (800, 2)):
        x_new, x_old, lw, ll = _cloud(n, seed, center)
        exact = kernels.boers_entropy_exact(x_new, x_old, lw, ll, **kw)
        lp_all = compiled.log_predictive_all(x_new, x_old, lw, **kw)
        assert abs(kernels.boers_from_log_predictive(lp_all, lw, ll) - exact) < 1e-9
        lp_dense = kernels.log_predictive_dense(x_new, x_old, lw, **kw)
        assert np.abs(lp_all - lp_dense).max() < 1e-9
        lp, delta, info = compiled.log_predictive_cells(x_new, x_old, lw, **kw)
        h = kernels.boers_from_log_predictive(lp, lw, ll)
        w_post = np.exp(ll + lw - kernels.logsumexp(ll + lw))
        bound = float(np.dot(w_post, delta))
        assert abs(h - exact) < 1e-9
        assert -1e-12 <= h - exact <= bound + 1e-12  # truncation only adds entropy
        lp_ref = kernels.log_predictive_exact(x_new, x_old, lw, **kw)
        assert np.all(lp <= lp_ref + 1e-12) and np.all(lp_ref - lp <= delta + 1e-12)
        assert info["pairs"] < n * n / 5  # the cell list skips most pairs of this cloud


@pytest.mark.parametrize(("std", "side"), [((0.01, 0.01, 0.004), 1.0),  # converged: big columns
                                          ((3.0, 3.0, 3.0), 0.5),  # wide: capped column grid
                                          ((0.1, 0.1, 0.0873), 0.34)])
def test_cells_any_layout_within_bound(std, side):
    """Whatever the column side or cloud shape, the truncated sum sits in [exact - delta, exact]
    (a bug in the windows, the seam or the sort loses or double-counts terms: turns this red)."""
    kw = {"motion": MOTION, "v": 0.2, "omega": 0.1}
    x_new, x_old, lw, _ = _cloud(700, 4, (2.0, 2.0, -np.pi + 0.002), std)
    lp, delta, info = compiled.log_predictive_cells(x_new, x_old, lw, side=side, **kw)
    lp_ref = kernels.log_predictive_exact(x_new, x_old, lw, **kw)
    assert np.all(lp <= lp_ref + 1e-12) and np.all(lp_ref - lp <= delta + 1e-12)
    assert info["pairs"] <= 700 * 700


def test_cells_recompute_rows_beyond_tolerance():
    """A tiny cutoff leaves large per-row bounds: those rows must be summed exactly."""
    kw = {"motion": MOTION, "v": 0.2, "omega": 0.0}
    x_new, x_old, lw, _ = _cloud(200, 3)
    lp, delta, info = compiled.log_predictive_cells(x_new, x_old, lw, cutoff_sigma=1.0,
                                                    row_tol=1e-6, **kw)
    lp_ref = kernels.log_predictive_exact(x_new, x_old, lw, **kw)
    assert info["exact_rows"] > 0 and np.all(delta <= 1e-6)
    assert np.all(lp_ref - lp <= delta + 1e-12)


@pytest.mark.parametrize(("center", "std"), [
    ((0.5, 2.25, 0.0), (0.1, 0.1, 0.0873)),  # the paper's initial cloud
    ((2.0, 2.0, -np.pi + 0.002), (0.03, 0.03, 0.05)),  # converged, straddling the seam
    ((2.0, 2.0, 0.3), (0.01, 0.2, 0.01)),  # spread along y: the slab is on y
    ((2.0, 2.0, 1.0), (0.05, 0.05, 3.0)),  # headings all round the circle: not on heading
])
def test_slab_within_tolerance_of_exact(center, std):
    """The small-N "auto" kernel: every row within 1e-10 nats of the exact sum (a slab that
    misses means within r, a wrong seam test or a wrong sort turns this red)."""
    kw = {"motion": MOTION, "v": 0.2, "omega": 0.1}
    x_new, x_old, lw, ll = _cloud(400, 7, center, std)
    lp, delta, info = compiled.log_predictive_slab(x_new, x_old, lw, **kw)
    lp_ref = kernels.log_predictive_exact(x_new, x_old, lw, **kw)
    assert np.abs(lp - lp_ref).max() < 1e-10 and np.all(delta <= 1e-10)
    assert info["pairs"] <= 400 * 400
    lp_small, _, info_small = compiled.log_predictive_slab(x_new, x_old, lw, cutoff_sigma=1.0,
                                                           row_tol=1e3, **kw)
    if std[1] > 0.1:  # a slab of 1 sigma along y keeps few pairs, and loses mass
        assert info_small["pairs"] < 400 * 400 / 4
        assert np.all(lp_small <= lp_ref + 1e-12) and (lp_ref - lp_small).max() > 1e-6
    assert np.array_equal(compiled.log_predictive(x_new, x_old, lw, **kw), lp)  # auto = slab


def _pair(backend_filter_kw, n=200, seed=5):
    out = []
    for backend in ("numpy", "numba"):
        pf = ParticleFilter(FIELD, n_particles=n, rng=np.random.default_rng(seed),
                            on_degenerate="skip", backend=backend, **backend_filter_kw)
        pf.initialize_gaussian((0.2, 0.3, 3.1), (0.1, 0.1, 0.1))  # near the corner, +-pi
        out.append(pf)
    return out


def test_filter_step_matches_numpy():
    a, b = _pair({"entropy_method": "auto"})
    rng = np.random.default_rng(9)
    for _ in range(25):
        om = rng.choice([-0.3, 0.3])
        z = 25000.0 + 300.0 * rng.standard_normal()
        ra, rb = a.step(0.2, om, z), b.step(0.2, om, z)
        assert np.abs(a.particles - b.particles).max() < 1e-12
        assert np.array_equal(np.isfinite(a.log_weights), np.isfinite(b.log_weights))
        fin = np.isfinite(a.log_weights)
        assert np.abs(a.log_weights[fin] - b.log_weights[fin]).max() < 1e-12
        assert ra["resampled"] == rb["resampled"]
        assert abs(ra["ess"] - rb["ess"]) < 1e-9
        assert abs(ra["entropy"] - rb["entropy"]) < 1e-9
    assert (~np.isfinite(a.log_weights)).sum() + a.last_update_skipped >= 0


def _planners(**kw):
    return (EERPlanner(FIELD, backend="numpy", **kw), EERPlanner(FIELD, backend="numba", **kw))


@pytest.mark.parametrize("kw", [{}, {"reference": "filter"}, {"n_hypotheses": 40},
                                {"weighting": "paper"},
                                {"weighting": "paper", "n_hypotheses": 320}])
def test_eer_matches_reference(kw):
    ref, fast = _planners(**kw)
    rng = np.random.default_rng(11)
    same = 0
    for k in range(40):
        # interior beliefs, and beliefs driving off the x = 0 edge with headings straddling
        # +-pi (about half of their hypotheses end off the map)
        cx = (rng.uniform(0.5, 5.5), rng.uniform(0.2, 0.24), rng.uniform(0.2, 0.24))[k % 3]
        th = (rng.uniform(-3, 3), np.pi - 0.005, -np.pi + 0.005)[k % 3]
        p = np.array([cx, rng.uniform(0.05, 4.4), th]) + rng.standard_normal((150, 3)) * (
            0.05, 0.05, 0.02)
        w = rng.dirichlet(np.ones(150))
        goal = rng.uniform(0, 4, 2)
        seed = 100 + k
        e_ref = ref.expected_entropy_reduction(p, w, np.random.default_rng(seed), 3.0)
        e_fast = fast.plan(p, w, goal, w_h=rng.uniform(0.5, 3), rng=np.random.default_rng(seed),
                           filter_entropy=3.0)
        assert np.all(np.isfinite(e_ref))
        assert np.abs(e_fast.eers - e_ref).max() < 1e-9
        r = ref.plan(p, w, goal, w_h=0.0, rng=np.random.default_rng(seed), fast=False,
                     filter_entropy=3.0)
        np.testing.assert_allclose(e_fast.d, r.d, rtol=1e-12, atol=0)  # sums in index order
        w_h = 2.0
        c_ref = w_h * ref.alpha ** e_ref + ref.w_d * r.d
        same += int(np.argmin(c_ref) == fast.plan(p, w, goal, w_h=w_h,
                                                  rng=np.random.default_rng(seed),
                                                  filter_entropy=3.0).index)
    assert same == 40


@pytest.mark.parametrize("theta", [0.3, np.pi - 0.004])
def test_eer_cell_list_matches_reference(theta):
    """From CELLS_MIN_M hypotheses on, the transition sums are truncated (cell list, rows
    above the tolerance summed in full): EER within 1e-9 bits of numpy's full sums."""
    m = compiled_eer.CELLS_MIN_M + 100
    ref = EERPlanner(FIELD, backend="numpy", n_hypotheses=m)
    fast = EERPlanner(FIELD, backend="numba", n_hypotheses=m)
    rng = np.random.default_rng(3)
    for k in range(3):
        p = np.array([2.0 + k, 1.5, theta]) + rng.standard_normal((300, 3)) * (0.04, 0.04, 0.02)
        w = rng.dirichlet(np.ones(300))
        e_ref = ref.expected_entropy_reduction(p, w, np.random.default_rng(k))
        e_fast = fast.plan(p, w, (5.0, 2.0), w_h=2.0, rng=np.random.default_rng(k))
        assert np.abs(e_fast.eers - e_ref).max() < 1e-9


def test_eer_unsupported_options_fall_back():
    ref, fast = _planners(weighting="paper", hypothesis_noise=True)
    p = np.array([2.0, 2.0, 0.0]) + np.random.default_rng(0).standard_normal((100, 3)) * 0.05
    w = np.full(100, 0.01)
    a = ref.plan(p, w, (5.5, 2.25), w_h=1.0, rng=np.random.default_rng(1))
    b = fast.plan(p, w, (5.5, 2.25), w_h=1.0, rng=np.random.default_rng(1))
    assert np.array_equal(a.eers, b.eers)


def test_episode_same_decisions():
    kw = {"w_h": 2.0, "seed": 3, "max_steps": 40, "n_particles": 150}
    a = run_episode(FIELD, backend="numpy", **kw)
    b = run_episode(FIELD, backend="numba", **kw)
    assert len(a) == len(b) and np.array_equal(a.omega.to_numpy(), b.omega.to_numpy())
    assert np.abs(a.entropy.to_numpy() - b.entropy.to_numpy()).max() < 1e-9
    assert np.array_equal(a.resampled.to_numpy(), b.resampled.to_numpy())
