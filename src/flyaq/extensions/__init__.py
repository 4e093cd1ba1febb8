"""flyaq.extensions."""
