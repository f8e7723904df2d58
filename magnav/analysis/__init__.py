"""magnav.analysis.claims."""
