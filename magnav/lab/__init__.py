"""magnav.lab.experiment."""
