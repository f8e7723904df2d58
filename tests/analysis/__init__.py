"""Tests of magnav.analysis."""
