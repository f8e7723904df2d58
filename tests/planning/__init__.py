"""Tests of magnav.planning."""
