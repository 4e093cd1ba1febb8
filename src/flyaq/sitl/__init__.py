"""flyaq.sitl."""
