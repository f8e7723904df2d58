"""Analysis of many runs: the paper's claims (:mod:`~magnav.analysis.claims`), bootstrap
intervals (:mod:`~magnav.analysis.intervals`), the ablations (:mod:`~magnav.analysis.ablations`),
the planner benchmark (:mod:`~magnav.analysis.benchmark`), the fault table
(:mod:`~magnav.analysis.fault_table`), IQR outliers (:mod:`~magnav.analysis.outliers`), the lab
runs of Figs. 8-9 (:mod:`~magnav.analysis.lab_runs`) and the tables and sentences the notebooks
print (:mod:`~magnav.analysis.report`).

``magnav.analysis`` was a module before the subpackages: its old names still resolve here for
one release, with a DeprecationWarning (:mod:`magnav._compat`).
"""

from magnav._compat import package_getattr

__getattr__ = package_getattr(__name__)
