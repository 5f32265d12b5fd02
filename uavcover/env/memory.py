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

    Why: a step of training or planning allocates and frees the same few large arrays
    (torch's and numpy's temporaries, 1-10 MB each). By default glibc serves each from a
    fresh mmap and unmaps it on free, so every step touches new pages: the actor's
    forward pass over 256 environments took 1,300 page faults, 4-5 ms of its 8 ms on
    this machine's VM. With the thresholds raised the blocks are reused (about 30
    faults). The price is that the process keeps its peak heap until it exits.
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
