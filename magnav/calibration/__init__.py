"""magnav.calibration."""
