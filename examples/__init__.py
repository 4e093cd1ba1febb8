"""The bundled example missions (package data for `flyaq demo`)."""
