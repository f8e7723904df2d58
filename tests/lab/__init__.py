"""Tests of magnav.lab."""
