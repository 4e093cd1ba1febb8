"""flyaq.geometry."""
