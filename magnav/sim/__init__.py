"""magnav.sim."""
