"""The C allocator's thresholds, raised once per process that solves.

glibc serves a block above its mmap threshold with a fresh mapping, and gives the top of its heap back
to the system above its trim threshold. A solve frees and allocates arrays of a few megabytes every
round (numpy's temporaries over the pairs, the compiled module's scratch), so with the defaults each
round faults their pages in again. On the active wrist's check segments (`--form best+gradient
--contract outer+inner+gradient`, a fresh process) the solve made 704,000 page faults with glibc's
defaults and 19,700 with the thresholds below, in 0.88x to 0.94x the time (three runs each,
alternately); on the check points and the box the time is the same (A/B). The memory a run
reaches at its peak is kept until it exits, never more (the same peak: 168 MB against 172 MB).
Elsewhere than glibc (no mallopt) nothing changes.
"""
from __future__ import annotations

import ctypes

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD = 32 << 20   # glibc's upper limit on 64-bit systems
TRIM_THRESHOLD = 256 << 20

_raised = False


def raise_thresholds() -> bool:
    """Raise the mmap and trim thresholds (once); True where the allocator took them."""
    global _raised
    if _raised:
        return True
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    _raised = bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) & bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return _raised
