"""core/allocator.py: dropping a buffer's unused tail frees its memory and keeps the
values before it."""

import numpy as np
import pytest

from rpim_par.core import allocator


def _resident_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


@pytest.mark.skipif(not allocator.release_tail(np.zeros(1), 0), reason="no madvise")
def test_release_tail_frees_the_tail_and_keeps_the_head():
    a = np.arange(40_000_000, dtype=float)  # 320 MB, written: resident
    before = _resident_mb()
    assert allocator.release_tail(a, 10_000_000)
    after = _resident_mb()
    print("resident MB", before, after)
    assert before - after > 200  # 3/4 of the buffer dropped (240 MB)
    assert np.array_equal(a[:10_000_000], np.arange(10_000_000, dtype=float))
    assert a[20_000_000] == 0.0  # a dropped page reads back as zeros


@pytest.mark.skipif(not allocator.release_range(np.zeros(1), 0, 0), reason="no madvise")
def test_release_range_frees_the_middle_and_keeps_both_ends():
    a = np.arange(40_000_000, dtype=float)  # 320 MB, written: resident
    before = _resident_mb()
    assert allocator.release_range(a, 10_000_000, 30_000_000)
    after = _resident_mb()
    assert before - after > 140  # half the buffer dropped (160 MB)
    assert np.array_equal(a[:10_000_000], np.arange(10_000_000, dtype=float))
    assert np.array_equal(a[30_000_000:], np.arange(30_000_000, 40_000_000, dtype=float))
    assert a[20_000_000] == 0.0


# A fresh process (compact_heap sets the process's malloc): a 16 MB block freed,
# then an 8 MB one allocated.  mallinfo2's hblks counts the blocks that have their
# own mapping: glibc's adaptive threshold has risen to 16 MB, so the 8 MB block
# comes from the heap (no new mapping); with compact_heap it is mapped (one more)
# and goes back to the system when freed.
_PROBE = """
import ctypes, ctypes.util, sys
import numpy as np
from rpim_par.core import allocator
set_up = allocator.compact_heap()
class Info(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                                                      "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]
libc = ctypes.CDLL(ctypes.util.find_library("c"))
libc.mallinfo2.restype = Info
big = np.ones(2 * 2**20)  # 16 MB
del big
before = libc.mallinfo2().hblks
mid = np.ones(2**20)  # 8 MB
print(set_up, libc.mallinfo2().hblks - before)
"""


def _probe(extra_env):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in allocator.GLIBC_VARIABLES + (allocator.HEAP_VARIABLE,)}
    out = subprocess.run([sys.executable, "-c", _PROBE], env={**env, **extra_env}, capture_output=True, text=True,
                         check=True).stdout.split()
    return out[0] == "True", int(out[1])


@pytest.mark.skipif(not hasattr(allocator._libc() or None, "mallinfo2"), reason="not glibc >= 2.33")
def test_compact_heap_maps_every_large_block_and_leaves_a_users_setting_alone():
    # (set up, new mappings for the 8 MB block)
    assert _probe({}) == (True, 1)
    assert _probe({"RPIM_PAR_HEAP": "glibc"}) == (False, 0)  # glibc's adaptive threshold
    assert _probe({"MALLOC_MMAP_THRESHOLD_": str(64 << 20)}) == (False, 0)  # the user's own threshold kept
