"""Tests of magnav.io."""
