"""Tests of magnav.sim."""
