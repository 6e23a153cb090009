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
