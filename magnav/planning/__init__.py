"""magnav.planning."""
