"""Process-wide memory-allocator settings for the compute loops."""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

# glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD = -1
_M_TOP_PAD = -2
_M_MMAP_THRESHOLD = -3

_done = False


def keep_freed_memory(threshold_bytes: int = 1 << 30, pad_bytes: int = 64 << 20) -> bool:
    """Have glibc's malloc keep freed blocks for reuse instead of handing them back to the
    kernel; True where it took effect (Linux with glibc), False elsewhere.

    Why: a training step allocates and frees the same few large arrays (torch's and
    numpy's temporaries, 1-10 MB each). By default glibc hands freed memory back to the
    kernel (a large block is unmapped; the top of the heap is trimmed once a few MB of it
    are free), so the next step faults the same pages in again: the actor's forward pass
    over 256 environments took 1,313 page faults a call, 8.8 ms, on this project's 2-core
    VM, and 28 faults, 3.9 ms, with the thresholds raised. The price is that the process
    keeps its peak heap until it exits.
    threshold_bytes: blocks at least this large still get their own mmap; pad_bytes:
    extra heap asked for at each growth.
    """
    global _done
    if _done:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    ok = all(
        mallopt(param, value)
        for param, value in (
            (_M_MMAP_THRESHOLD, threshold_bytes),
            (_M_TRIM_THRESHOLD, threshold_bytes),
            (_M_TOP_PAD, pad_bytes),
        )
    )
    _done = ok
    return ok
