"""magnav: uncertainty-aware magnetic navigation.

Particle-filter localisation on a known scalar magnetic anomaly map, Boers-type entropy
estimates of the belief, and an expected-entropy-reduction (EER) motion planner, after
Penumarti et al., "Real-time Uncertainty-Aware Motion Planning for Magnetic-based Navigation".
The package layout is in the README ("Layout"); the corrections to the paper's printed
equations are in ``docs/corrections.md``; every paper value and inferred default is in
:mod:`magnav.params`.

The main API is importable from here::

    from magnav import GridMap, load_field, run_episode
    field = load_field("synthetic")
    df = run_episode(field, w_h=5.0, seed=0)
"""

from magnav.calibration.tolles_lawson import TollesLawson
from magnav.estimation.particle_filter import ParticleFilter
from magnav.io.datasets import load_field
from magnav.maps.grid import GridMap, gaussian_peak_map
from magnav.planning.eer import EERPlanner
from magnav.sim.episode import run_episode, run_sweep
from magnav.sim.metrics import summarize_episode

__version__ = "0.1.0"

__all__ = ["GridMap", "gaussian_peak_map", "load_field", "ParticleFilter", "EERPlanner",
           "TollesLawson", "run_episode", "run_sweep", "summarize_episode", "__version__"]
