"""magnav.estimation."""
