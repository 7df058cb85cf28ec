"""structural stage."""
