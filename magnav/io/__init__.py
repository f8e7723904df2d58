"""magnav.io."""
