"""Tests of magnav.repro."""
