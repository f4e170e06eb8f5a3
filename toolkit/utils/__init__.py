"""Small helpers shared across the toolkit's packages."""
