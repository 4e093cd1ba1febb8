"""flyaq.check."""
