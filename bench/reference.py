r"""Naive reference implementation of one closed-loop cycle (benchmark and test oracle).

A direct transcription of the corrected equations (``docs/corrections.md``) with Python loops over
particles, actions and hypotheses and scalar :mod:`math`: no numpy vectorisation except for
drawing the random numbers, which are drawn with the same calls, in the same order and the
same shapes as the vectorised code (:class:`magnav.estimation.particle_filter.ParticleFilter`,
:meth:`magnav.planning.eer.EERPlanner.plan`, on either backend of
:mod:`magnav.estimation.backend`), so both see the same random numbers.

Only the default options are transcribed: horizon-end EER update, corrected 1/M weighting,
"predicted" reference entropy, noise-free hypotheses, "reject" off-map likelihood, systematic
resampling, a bilinear :class:`magnav.maps.grid.GridMap`.

``naive_cycle`` and ``fast_cycle`` run the same cycle as :func:`magnav.sim.episode.run_episode`:
plan, true motion, magnetometer, filter predict, update (Boers entropy before resampling),
estimate, ESS, resampling when ESS < N/2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from magnav.estimation.models import MeasurementModel, MotionModel
from magnav.estimation.particle_filter import ParticleFilter
from magnav.planning.eer import DISTANCE_UNITS, EERPlanner

__all__ = ["NaiveFilter", "naive_boers_entropy", "naive_plan", "naive_cycle", "fast_cycle",
           "CycleState", "make_state"]

TWO_PI = 2.0 * math.pi
LN2 = math.log(2.0)


def _wrap(a: float) -> float:
    """Wrap to (-pi, pi] (Python's float % has numpy.mod's sign convention)."""
    return math.pi - (math.pi - a) % TWO_PI


def _bilinear(field, px: float, py: float) -> tuple[float, bool]:
    """Map value at the point clamped into the map, and whether it was inside."""
    xs, ys, vals = field.x, field.y, field.values
    x0, x1, y0, y1 = float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1])
    cx, cy = min(max(px, x0), x1), min(max(py, y0), y1)
    inside = cx == px and cy == py
    nx, ny = len(xs), len(ys)
    tx = (cx - x0) / ((x1 - x0) / (nx - 1))
    ty = (cy - y0) / ((y1 - y0) / (ny - 1))
    i = min(max(int(math.floor(tx)), 0), nx - 2)
    j = min(max(int(math.floor(ty)), 0), ny - 2)
    fx, fy = tx - i, ty - j
    v00, v10 = float(vals[j, i]), float(vals[j, i + 1])
    v01, v11 = float(vals[j + 1, i]), float(vals[j + 1, i + 1])
    gx = 1.0 - fx
    return (1.0 - fy) * (gx * v00 + fx * v10) + fy * (gx * v01 + fx * v11), inside


def _f(state, v: float, omega: float, dt: float):
    """Noise-free unicycle step f(x, u)."""
    x, y, th = state
    return (x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, _wrap(th + omega * dt))


def _log_transition(xi, xj, v: float, omega: float, motion: MotionModel) -> float:
    """log N(x_i; f(x_j, u), Q), heading difference wrapped."""
    sx, sy, st = motion.noise_std
    mx, my, mt = _f(xj, v, omega, motion.dt)
    dth = xi[2] - mt
    dth -= TWO_PI * round(dth / TWO_PI)
    q = ((xi[0] - mx) / sx) ** 2 + ((xi[1] - my) / sy) ** 2 + (dth / st) ** 2
    return -0.5 * q - 1.5 * math.log(TWO_PI) - math.log(sx * sy * st)


def _lse(values) -> float:
    m = max(values)
    if m == -math.inf:
        return -math.inf
    return m + math.log(sum(math.exp(a - m) for a in values))


def _log_lik(z: float, predicted: float, inside: bool, sigma: float) -> float:
    if not inside:
        return -math.inf
    r = (z - predicted) / sigma
    return -0.5 * r * r - math.log(sigma) - 0.5 * math.log(TWO_PI)


def naive_boers_entropy(x_new, x_old, log_w_prev, log_lik, motion: MotionModel, v: float,
                        omega: float) -> float:
    """Boers et al. (2010), corrected form, by a double loop [nats]."""
    n = len(x_new)
    log_pred = [_lse([_log_transition(x_new[i], x_old[j], v, omega, motion) + log_w_prev[j]
                      for j in range(n)]) for i in range(n)]
    return _naive_boers_from_log_pred(log_pred, log_w_prev, log_lik)


def _naive_boers_from_log_pred(log_pred, log_w_prev, log_lik) -> float:
    """The Boers sums over particles, given log sum_j p(x_i | x_j) w_j for every i [nats]."""
    n = len(log_pred)
    if log_lik is None:
        return -sum(math.exp(log_w_prev[i]) * log_pred[i] for i in range(n)
                    if log_w_prev[i] > -math.inf)
    a = [log_lik[i] + log_w_prev[i] for i in range(n)]
    log_ev = _lse(a)
    h = log_ev
    for i in range(n):
        w_post = math.exp(a[i] - log_ev)
        if w_post > 0:
            h -= w_post * (log_lik[i] + log_pred[i])
    return h


def _systematic(weights, m: int, u: float) -> list[int]:
    cum, c = [], 0.0
    for w in weights:
        c += w
        cum.append(c)
    out, k = [], 0
    for i in range(m):
        pos = (u + i) / m * cum[-1]
        while k < len(cum) - 1 and cum[k] <= pos:
            k += 1
        out.append(k)
    return out


def naive_plan(planner: EERPlanner, particles, weights, goal, w_h: float,
               rng: np.random.Generator) -> tuple[int, list[float]]:
    """Index of the chosen action and the EER [bits] of every action (loops everywhere)."""
    pl, motion, sigma = planner, planner.motion, planner.measurement.sigma
    m, hzn, dt = pl.m, pl.horizon, motion.dt
    idx = _systematic(weights, m, float(rng.random()))
    noise = rng.standard_normal((hzn, m, 3)) * motion.std
    x0 = [tuple(float(c) for c in particles[k]) for k in idx]
    eers, costs = [], []
    # expected position: posterior mean and circular-mean heading
    mx = sum(w * p[0] for w, p in zip(weights, particles, strict=True))
    my = sum(w * p[1] for w, p in zip(weights, particles, strict=True))
    mth = math.atan2(sum(w * math.sin(p[2]) for w, p in zip(weights, particles, strict=True)),
                     sum(w * math.cos(p[2]) for w, p in zip(weights, particles, strict=True)))
    for omega in pl.omegas.tolist():
        xs, prev = list(x0), list(x0)
        for t in range(hzn):
            prev = xs
            xs = []
            for i, s in enumerate(prev):
                fx, fy, ft = _f(s, pl.v, omega, dt)
                xs.append((fx + noise[t, i, 0], fy + noise[t, i, 1], _wrap(ft + noise[t, i, 2])))
        vals = [_bilinear(pl.field, s[0], s[1]) for s in xs]
        log_pred = [_lse([_log_transition(xs[i], prev[j], pl.v, omega, motion)
                          for j in range(m)]) - math.log(m) for i in range(m)]
        uniform = [-math.log(m)] * m
        h_ref = _naive_boers_from_log_pred(log_pred, uniform, None)
        h_post_sum = 0.0
        for h in range(m):
            z_h = vals[h][0]
            ll = [_log_lik(z_h, vals[i][0], vals[i][1], sigma) for i in range(m)]
            h_post_sum += _naive_boers_from_log_pred(log_pred, uniform, ll)
        eer = (h_ref - h_post_sum / m) / LN2
        hx = mx + pl.v * dt * math.cos(mth + omega * dt)
        hy = my + pl.v * dt * math.sin(mth + omega * dt)
        d = math.hypot(hx - goal[0], hy - goal[1]) * DISTANCE_UNITS[pl.distance_unit]
        eers.append(eer)
        costs.append(w_h * pl.alpha ** eer + pl.w_d * d)
    return min(range(len(costs)), key=costs.__getitem__), eers


class NaiveFilter:
    """Bootstrap particle filter with Python loops (the same random draws as ParticleFilter)."""

    def __init__(self, field, particles, log_weights, motion: MotionModel,
                 measurement: MeasurementModel, rng: np.random.Generator,
                 resample_threshold: float = 0.5) -> None:
        self.field, self.motion, self.measurement, self.rng = field, motion, measurement, rng
        self.particles = [tuple(float(c) for c in p) for p in particles]
        self.log_weights = [float(a) for a in log_weights]
        self.threshold = resample_threshold
        self.entropy = math.nan
        self._prev = None

    @property
    def weights(self) -> list[float]:
        return [math.exp(a) for a in self.log_weights]

    def predict(self, v: float, omega: float) -> None:
        n = len(self.particles)
        eps = self.rng.standard_normal((n, 3))
        std = self.motion.noise_std
        self._prev = (self.particles, self.log_weights, v, omega)
        out = []
        for i, s in enumerate(self.particles):
            fx, fy, ft = _f(s, v, omega, self.motion.dt)
            out.append((fx + eps[i, 0] * std[0], fy + eps[i, 1] * std[1],
                        _wrap(ft + eps[i, 2] * std[2])))
        self.particles = out

    def update(self, z: float) -> float:
        sigma = self.measurement.sigma
        ll = []
        for s in self.particles:
            val, inside = _bilinear(self.field, s[0], s[1])
            ll.append(_log_lik(z, val, inside, sigma))
        a = [lw + li for lw, li in zip(self.log_weights, ll, strict=True)]
        total = _lse(a)
        x_old, lw_old, v, omega = self._prev
        if total == -math.inf:  # skip the measurement
            self.entropy = naive_boers_entropy(self.particles, x_old, lw_old, None,
                                               self.motion, v, omega)
            return self.entropy
        self.log_weights = [ai - total for ai in a]
        self.entropy = naive_boers_entropy(self.particles, x_old, lw_old, ll, self.motion, v,
                                           omega)
        return self.entropy

    def estimate(self) -> tuple[float, float, float]:
        w = self.weights
        mx = sum(wi * p[0] for wi, p in zip(w, self.particles, strict=True))
        my = sum(wi * p[1] for wi, p in zip(w, self.particles, strict=True))
        mth = math.atan2(sum(wi * math.sin(p[2]) for wi, p in zip(w, self.particles, strict=True)),
                         sum(wi * math.cos(p[2]) for wi, p in zip(w, self.particles, strict=True)))
        return mx, my, mth

    def ess(self) -> float:
        return 1.0 / sum(wi * wi for wi in self.weights)

    def resample_if_needed(self) -> bool:
        n = len(self.particles)
        if self.ess() >= self.threshold * n:
            return False
        w = self.weights
        total = sum(w)
        w = [wi / total for wi in w]
        idx = _systematic(w, n, float(self.rng.random()))
        self.particles = [self.particles[k] for k in idx]
        self.log_weights = [-math.log(n)] * n
        return True


@dataclass
class CycleState:
    """Everything one cycle needs: field, goal, w_h, truth, filter, planner and generators."""

    field: object
    goal: np.ndarray
    w_h: float
    truth: np.ndarray
    pf: object
    planner: EERPlanner
    rng_plan: np.random.Generator
    rng_truth: np.random.Generator
    rng_sensor: np.random.Generator
    last: dict | None = None


def make_state(field, *, naive: bool, n_particles: int = 250, n_hypotheses: int = 30,
               seed: int = 0, w_h: float = 1.0, start=(0.5, 2.25, 0.0), goal=(5.5, 2.25),
               init_std=(0.1, 0.1, 0.08726646259971647), entropy_method: str = "auto",
               sigma: float = 150.0) -> CycleState:
    """The same initial state for the vectorised (``naive=False``) and the naive cycle."""
    motion, sensor = MotionModel(), MeasurementModel(sigma=sigma)
    ss = np.random.SeedSequence(seed)
    rng_truth, rng_sensor, rng_filter, rng_plan = (np.random.default_rng(s) for s in ss.spawn(4))
    pf = ParticleFilter(field, n_particles=n_particles, motion=motion, measurement=sensor,
                        rng=rng_filter, on_degenerate="skip", entropy_method=entropy_method)
    pf.initialize_gaussian(start, init_std)
    if naive:
        pf = NaiveFilter(field, pf.particles, pf.log_weights, motion, sensor, rng_filter)
    planner = EERPlanner(field, n_hypotheses=n_hypotheses, motion=motion, measurement=sensor)
    return CycleState(field, np.asarray(goal, float), float(w_h), np.asarray(start, float), pf,
                      planner, rng_plan, rng_truth, rng_sensor)


def fast_cycle(st: CycleState, lap=None) -> dict:
    """One cycle with the vectorised code (ParticleFilter(entropy_method=...),
    EERPlanner.plan, on the backend the state was built with).

    ``lap(name)``, if given, is called after each part of the cycle (see
    :data:`CYCLE_PARTS`), e.g. to time them one by one."""
    lap = lap or (lambda name: None)
    pf, pl = st.pf, st.planner
    plan = pl.plan(pf.particles, pf.weights, st.goal, w_h=st.w_h, rng=st.rng_plan,
                   filter_entropy=pf.entropy)
    lap("plan")
    st.truth = pl.motion.sample(st.truth, plan.v, plan.omega, st.rng_truth)
    lap("truth")
    z = float(pl.measurement.sample(st.field, st.truth[0], st.truth[1], st.rng_sensor))
    lap("reading")
    pf.predict(plan.v, plan.omega)
    lap("predict")
    pf.update(z)
    lap("update")
    est = pf.estimate()
    ess = pf.ess()
    resampled = pf.resample_if_needed()
    lap("estimate_ess_resample")
    st.last = {"index": plan.index, "eer": plan.eers, "entropy": pf.entropy, "z": z,
               "mean": est.mean, "ess": ess, "resampled": resampled}
    return st.last


#: the parts of :func:`fast_cycle`, in order (the names it passes to ``lap``)
CYCLE_PARTS = ("plan", "truth", "reading", "predict", "update", "estimate_ess_resample")


def naive_cycle(st: CycleState) -> dict:
    """The same cycle with :func:`naive_plan` and :class:`NaiveFilter`."""
    pf, pl = st.pf, st.planner
    j, eers = naive_plan(pl, pf.particles, pf.weights, st.goal, st.w_h, st.rng_plan)
    omega = float(pl.omegas[j])
    st.truth = pl.motion.sample(st.truth, pl.v, omega, st.rng_truth)
    z = float(pl.measurement.sample(st.field, st.truth[0], st.truth[1], st.rng_sensor))
    pf.predict(pl.v, omega)
    pf.update(z)
    mean = pf.estimate()
    ess = pf.ess()
    resampled = pf.resample_if_needed()
    st.last = {"index": j, "eer": np.asarray(eers), "entropy": pf.entropy, "z": z,
               "mean": np.asarray(mean), "ess": ess, "resampled": resampled}
    return st.last
