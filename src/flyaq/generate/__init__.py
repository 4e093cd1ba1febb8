"""flyaq.generate."""
