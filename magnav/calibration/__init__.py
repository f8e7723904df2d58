"""Calibration of the magnetometer against the platform's own field: the Tolles-Lawson design
matrix (:mod:`~magnav.calibration.design`), its fit and compensation
(:mod:`~magnav.calibration.tolles_lawson`), and the planar heading model of surveys taken at
several headings (:mod:`~magnav.calibration.heading`)."""
