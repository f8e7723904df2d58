"""Figures: saving them byte-identically with their parameters (:mod:`~magnav.viz.figures`),
the plots (:mod:`~magnav.viz.plotting`, :mod:`~magnav.viz.schematic`) and the JupyterLab
explorer (:mod:`~magnav.viz.explore`, :mod:`~magnav.viz.explore_app`)."""
