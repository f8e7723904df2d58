"""Peer particle filters on the magnav model, run in the benchmark venv (.venv-bench).

Usage: ``python bench/peers.py INPUT.npz OUTPUT.json [--reps R]``. ``INPUT.npz`` (written by
``scripts/bench.py``) holds the map grid, the initial particles, the controls and the
measurement sequence; every library runs the same unicycle model (noise std, dt), the same
bilinear map likelihood (sigma) and the same readings, resampling systematically when
ESS < N/2 where the library allows it. Each library's step (predict + update + its resampling
check) is timed per step; the JSON has the median [us] per library, or null and the reason.

Does not import magnav (the bench venv has only numpy/scipy and the peers).
"""

from __future__ import annotations

import json
import os
import sys
import time

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_v] = "1"

import numpy as np  # noqa: E402

RNG = np.random.default_rng(0)


class Model:
    """Unicycle + bilinear-map Gaussian likelihood, vectorised over particles (N, 3)."""

    def __init__(self, d):
        self.gx, self.gy, self.vals = d["map_x"], d["map_y"], d["map_values"]
        self.std = d["motion_std"]
        self.dt = float(d["dt"])
        self.sigma = float(d["sigma"])

    def mean(self, p, v, omega):
        th = p[:, 2]
        out = np.empty_like(p)
        out[:, 0] = p[:, 0] + v * np.cos(th) * self.dt
        out[:, 1] = p[:, 1] + v * np.sin(th) * self.dt
        out[:, 2] = th + omega * self.dt
        return out

    def field(self, px, py):
        x0, y0 = self.gx[0], self.gy[0]
        dx, dy = self.gx[1] - x0, self.gy[1] - y0
        nx, ny = self.gx.size, self.gy.size
        cx = np.clip(px, x0, self.gx[-1])
        cy = np.clip(py, y0, self.gy[-1])
        tx, ty = (cx - x0) / dx, (cy - y0) / dy
        i = np.minimum(tx.astype(np.intp), nx - 2)
        j = np.minimum(ty.astype(np.intp), ny - 2)
        fx, fy = tx - i, ty - j
        v = self.vals
        return ((1 - fy) * ((1 - fx) * v[j, i] + fx * v[j, i + 1])
                + fy * ((1 - fx) * v[j + 1, i] + fx * v[j + 1, i + 1]))

    def loglik(self, z, p):
        r = (z - self.field(p[:, 0], p[:, 1])) / self.sigma
        return -0.5 * r * r - np.log(self.sigma) - 0.5 * np.log(2 * np.pi)


def _version(dist):
    from importlib.metadata import version

    return version(dist)


def _median_us(times):
    return float(np.median(times) * 1e6)


def run_pfilter(d, model, reps):
    import pfilter

    ctrl, zs, p0 = d["controls"], d["z"], d["particles"]
    n = p0.shape[0]
    times = []
    state = {"u": (0.0, 0.0)}
    for _ in range(reps):
        pf = pfilter.ParticleFilter(
            prior_fn=lambda k: p0.copy(), n_particles=n,
            dynamics_fn=lambda x: model.mean(x, *state["u"]),
            noise_fn=lambda x: x + RNG.standard_normal(x.shape) * model.std,
            observe_fn=lambda x: model.field(x[:, 0], x[:, 1])[:, None],
            weight_fn=lambda hyp, obs: np.exp(-0.5 * ((hyp[:, 0] - obs[0, 0])
                                                      / model.sigma) ** 2),
            resample_fn=pfilter.systematic_resample, n_eff_threshold=0.5)
        for k in range(len(zs)):
            state["u"] = tuple(ctrl[k])
            t0 = time.perf_counter()
            pf.update(np.array([zs[k]]))
            times.append(time.perf_counter() - t0)
    return _median_us(times), {"version": _version("pfilter")}


def run_particles(d, model, reps):
    import particles  # noqa: F401  (SMC below)
    from particles import distributions as dists
    from particles import state_space_models as ssm

    ctrl, zs, p0 = d["controls"], d["z"], d["particles"]
    n = p0.shape[0]
    cov = np.diag(model.std ** 2)

    class MagNav(ssm.StateSpaceModel):
        default_params = {}

        def PX0(self):
            return dists.MvNormal(loc=p0.mean(axis=0), cov=np.cov(p0.T))

        def PX(self, t, xp):
            v, om = ctrl[t - 1] if t > 0 else (0.0, 0.0)
            return dists.MvNormal(loc=model.mean(xp, v, om), cov=cov)

        def PY(self, t, xp, x):
            return dists.Normal(loc=model.field(x[:, 0], x[:, 1]), scale=model.sigma)

    times = []
    for _ in range(reps):
        fk = ssm.Bootstrap(ssm=MagNav(), data=list(zs))
        alg = particles.SMC(fk=fk, N=n, resampling="systematic", ESSrmin=0.5,
                            store_history=False, collect=None, verbose=False)
        next(alg)  # t = 0: initial sample (not timed: it draws from PX0)
        for _k in range(1, len(zs)):
            t0 = time.perf_counter()
            next(alg)
            times.append(time.perf_counter() - t0)
    return _median_us(times), {"version": _version("particles"),
                               "note": "SMC iterator: resample-if-ESS<N/2, move, reweight"}


def run_stonesoup(d, model, reps):
    import datetime

    from stonesoup.base import Property
    from stonesoup.models.base import GaussianModel, TimeInvariantModel
    from stonesoup.models.measurement.nonlinear import NonLinearGaussianMeasurement
    from stonesoup.models.transition.base import TransitionModel
    from stonesoup.predictor.particle import ParticlePredictor
    from stonesoup.resampler.particle import ESSResampler, SystematicResampler
    from stonesoup.types.array import StateVectors
    from stonesoup.types.detection import Detection
    from stonesoup.types.hypothesis import SingleHypothesis
    from stonesoup.types.state import ParticleState
    from stonesoup.updater.particle import ParticleUpdater

    ctrl, zs, p0 = d["controls"], d["z"], d["particles"]
    n = p0.shape[0]
    control = {"u": (0.0, 0.0)}

    class Unicycle(TransitionModel, GaussianModel, TimeInvariantModel):
        noise_std: np.ndarray = Property(doc="std")

        @property
        def ndim_state(self):
            return 3

        def covar(self, **kwargs):
            return np.diag(self.noise_std ** 2)

        def function(self, state, noise=False, **kwargs):
            sv = np.asarray(state.state_vector)
            out = model.mean(sv.T, *control["u"]).T
            if isinstance(noise, bool) and noise:
                out = out + RNG.standard_normal(out.shape) * self.noise_std[:, None]
            elif not isinstance(noise, bool):
                out = out + np.asarray(noise)
            return StateVectors(out)

    class MapMeasurement(NonLinearGaussianMeasurement):
        @property
        def ndim_meas(self):
            return 1

        def function(self, state, noise=False, **kwargs):
            sv = np.asarray(state.state_vector)
            return StateVectors(model.field(sv[0], sv[1])[None, :])

    trans = Unicycle(noise_std=np.asarray(model.std))
    meas = MapMeasurement(ndim_state=3, mapping=(0, 1, 2),
                          noise_covar=np.array([[model.sigma ** 2]]))
    predictor = ParticlePredictor(transition_model=trans)
    updater = ParticleUpdater(measurement_model=meas,
                              resampler=ESSResampler(threshold=n / 2,
                                                     resampler=SystematicResampler()))
    t_start = datetime.datetime(2026, 1, 1)
    dt = datetime.timedelta(seconds=model.dt)
    times = []
    for _ in range(reps):
        prior = ParticleState(StateVectors(p0.T.copy()), log_weight=np.full(n, -np.log(n)),
                              timestamp=t_start)
        for k in range(len(zs)):
            control["u"] = tuple(ctrl[k])
            ts = t_start + (k + 1) * dt
            det = Detection(np.array([[zs[k]]]), timestamp=ts, measurement_model=meas)
            t0 = time.perf_counter()
            pred = predictor.predict(prior, timestamp=ts)
            prior = updater.update(SingleHypothesis(pred, det))
            times.append(time.perf_counter() - t0)
    return _median_us(times), {"version": _version("stonesoup")}


def main(argv):
    inp, out = argv[1], argv[2]
    reps = int(argv[argv.index("--reps") + 1]) if "--reps" in argv else 5
    d = dict(np.load(inp))
    model = Model(d)
    np.random.seed(0)  # noqa: NPY002  (particles/stonesoup resamplers use the global state)
    result = {"numpy": np.__version__, "python": sys.version.split()[0], "peers": {}}
    try:
        import threadpoolctl
        result["threadpools"] = [{k: i.get(k) for k in ("internal_api", "num_threads")}
                                 for i in threadpoolctl.threadpool_info()]
    except ImportError:
        pass
    for name, fn in (("pfilter", run_pfilter), ("particles", run_particles),
                     ("stonesoup", run_stonesoup)):
        try:
            fn(d, model, 1)  # warm-up (imports, caches, numba compilation)
            us, meta = fn(d, model, reps)
            result["peers"][name] = {"step_us": us, **meta}
        except Exception as exc:  # a peer that cannot run is recorded, not fatal
            result["peers"][name] = {"step_us": None, "reason": f"{type(exc).__name__}: {exc}"}
        print(f"{name}: {result['peers'][name]}", flush=True)
    with open(out, "w") as f:
        json.dump(result, f, indent=2)


if __name__ == "__main__":
    main(sys.argv)
