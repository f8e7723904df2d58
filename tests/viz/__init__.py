"""Tests of magnav.viz."""
