"""One campaign run per output folder at a time.

Two ``quav-ftc campaign --resume`` on one ``--out`` would both read the same recorded runs and run
the missing ones twice (measured: 45 run ids recorded twice, wrong counts in the summary). The
folder's lock file is held with ``fcntl.flock`` for the whole run: the kernel releases it when the
holder ends however it ends (a kill -9 included), so a lock left behind by a killed run is seen as
stale and taken over, never waited for. The file names the holder (host, pid, start) for the
message a second run gets.
"""

from __future__ import annotations

import fcntl
import os
import socket
import time
from contextlib import contextmanager
from pathlib import Path

LOCK_NAME = ".campaign.lock"


class OutputBusy(ValueError):
    """Another process is running a campaign into the same folder; the message names it."""


@contextmanager
def output_lock(out_dir: Path):
    """Hold ``out_dir``'s campaign lock (the folder is created); raise :class:`OutputBusy` if another run holds it."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"{out_dir}: exists and is not a folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / LOCK_NAME
    handle = open(path, "a+", encoding="utf-8")
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise OutputBusy(f"{out_dir}: a campaign is running into this folder ({holder}); wait for it to "
                             f"finish or choose another --out") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"host {socket.gethostname()}, pid {os.getpid()}, since "
                     f"{time.strftime('%Y-%m-%d %H:%M:%S', time.localtime())}\n")
        handle.flush()
        yield path
    finally:
        handle.close()  # releases the lock; the file stays, unlocked, for the next run


__all__ = ["LOCK_NAME", "OutputBusy", "output_lock"]
