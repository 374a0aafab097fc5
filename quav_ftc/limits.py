"""What this machine can hold: the one measure of free memory the layers check runs against.

The core's simulator and the generic co-simulation master both refuse a run the machine cannot
hold before doing any work, and neither may import the other (docs/architecture.md), so the
measure lives below both. Standard library only.
"""

from __future__ import annotations

import os


def available_memory() -> int:
    """Bytes of memory this machine can give a new run now (``MemAvailable``, else the free pages)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


__all__ = ["available_memory"]
