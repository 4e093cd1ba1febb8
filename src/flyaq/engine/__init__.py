"""flyaq.engine."""
