"""defects stage."""
