"""Benchmarks of magnav: the timing driver (:mod:`bench.bench`), the naive loop oracle
(:mod:`bench.reference`) and the peer particle filters (:mod:`bench.peers`, run in its own
venv). Not part of the installed package; run from the repository root.
"""
