"""Tests of magnav.estimation."""
