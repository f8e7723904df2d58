"""magnav.viz."""
