"""magnav.repro."""
