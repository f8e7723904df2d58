"""Tests of magnav.calibration."""
