"""Reproduction: the notebook runner of ``make figures`` (:mod:`~magnav.repro.notebooks`), the
check of the committed notebooks (:mod:`~magnav.repro.notebook_check`) and the comparison of
regenerated tables with the committed ones (``make verify``, :mod:`~magnav.repro.verify`)."""
