"""A small package bundled by the package_user slave; it imports its own modules relatively."""

from .scale import FACTOR
