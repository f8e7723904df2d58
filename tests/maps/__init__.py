"""Tests of magnav.maps."""
