"""Freed memory kept in the process, so that a training step does not page-fault its tensors in.

A training step allocates and frees the same tensors every step: the networks'
activations and their gradients, and the objective's maps, from a few hundred KiB to
tens of MiB each. glibc's ``malloc`` serves large blocks by mapping fresh pages from
the kernel and unmaps them when they are freed (above ``M_MMAP_THRESHOLD``, which it
raises by itself as such blocks are freed), and it gives the free top of its heap
back to the kernel once that exceeds ``M_TRIM_THRESHOLD``. Either way the next step
gets its memory as new pages, and the kernel zero-fills each 4 KiB page on its first
touch: a page fault per page, thousands per step, in the step's time.

:func:`keep_freed_memory` sets both thresholds once for the process: blocks up to
``max_block_bytes`` come from the heap, and the heap is not trimmed, so a step reuses
the pages of the step before it. Only speed and the resident set change (the process
keeps the memory of its largest step instead of returning it between steps); no value
computed changes. The ``depthnormal`` command line calls it at start; a script of your
own can call it first thing. It does nothing where the C library is not glibc (macOS,
Windows, musl), and tensors on a GPU are not affected (PyTorch caches their memory
itself).
"""

from __future__ import annotations

import ctypes
import platform

__all__ = ["keep_freed_memory"]

# mallopt's parameter numbers (glibc <malloc.h>).
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
#: glibc's largest mmap threshold on 64-bit systems (DEFAULT_MMAP_THRESHOLD_MAX).
_MAX_MMAP_THRESHOLD = 32 * 1024 * 1024
_NEVER_TRIM = 2**31 - 1  # mallopt takes an int


def keep_freed_memory(*, max_block_bytes: int = _MAX_MMAP_THRESHOLD) -> bool:
    """Keep freed blocks of up to ``max_block_bytes`` in the process heap for reuse (glibc only).

    Args:
        max_block_bytes: blocks up to this size are served from the heap and kept
            there when freed; larger ones are still mapped and unmapped. Between 1 and
            32 MiB, glibc's limit on 64-bit systems (the default).

    Returns:
        True when the C library is glibc and took both settings; False elsewhere,
        where nothing changes.

    Raises:
        ValueError: when ``max_block_bytes`` is not an int in ``[1, 32 MiB]``.

    The settings are process-wide and last for the life of the process (module
    documentation); they change how fast memory is handed out, never a value.

    Example:
        >>> import platform
        >>> keep_freed_memory() == (platform.libc_ver()[0] == "glibc")
        True
    """
    if (
        isinstance(max_block_bytes, bool)
        or not isinstance(max_block_bytes, int)
        or not 1 <= max_block_bytes <= _MAX_MMAP_THRESHOLD
    ):
        raise ValueError(
            f"max_block_bytes must be an int in [1, {_MAX_MMAP_THRESHOLD}], got {max_block_bytes!r}"
        )
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return False
    mmap_set = libc.mallopt(_M_MMAP_THRESHOLD, max_block_bytes)
    trim_set = libc.mallopt(_M_TRIM_THRESHOLD, _NEVER_TRIM)
    return bool(mmap_set) and bool(trim_set)
