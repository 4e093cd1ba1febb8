"""flyaq.export."""
