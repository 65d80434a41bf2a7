"""A file synced to disk off the caller's thread (the bag writer's, whose caller may be a 1 kHz
control loop)."""
from __future__ import annotations

import os
import threading


class FileSyncer:
    """A thread that syncs a file to disk each time it is asked (``wanted``), until ``stop``:
    a sync can take milliseconds, and the writer's caller may be a 1 kHz control loop (the
    recorder in a container). It releases the GIL while the disk works."""

    def __init__(self, fd: int):
        self.fd, self.stop = fd, False
        self.wanted = threading.Event()
        self.thread = threading.Thread(target=self._loop, name='bag_fsync', daemon=True)
        self.thread.start()

    def close(self) -> None:
        """Stop the thread (after the sync under way, if any)."""
        self.stop = True
        self.wanted.set()
        self.thread.join(timeout=5.0)

    def _loop(self) -> None:
        while True:
            self.wanted.wait()
            self.wanted.clear()
            if self.stop:
                return
            try:
                os.fsync(self.fd)
            except OSError:
                return
