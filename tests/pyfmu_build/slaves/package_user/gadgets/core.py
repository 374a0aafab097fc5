"""Functions of the bundled package, using a sibling module through a relative import."""

from .scale import FACTOR


def scaled(value: float) -> float:
    return FACTOR * value
