"""Constants of the bundled package."""

FACTOR = 3.0
