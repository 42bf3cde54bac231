"""The cores this process may run on (its CPU affinity where the OS has one): how many
compilers, plot processes, deflate threads and study workers to start at once."""

from __future__ import annotations

import os


def available_cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else \
        (os.cpu_count() or 1)
