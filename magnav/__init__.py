"""magnav: uncertainty-aware magnetic navigation.

Particle-filter localisation on a known scalar magnetic anomaly map, Boers-type entropy
estimates of the belief, and an expected-entropy-reduction (EER) motion planner, after
Penumarti et al., "Real-time Uncertainty-Aware Motion Planning for Magnetic-based Navigation".
"""

__version__ = "0.1.0"
