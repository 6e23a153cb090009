"""Freed memory back to the operating system (glibc malloc, Linux), at chosen points.

glibc returns a large block (mmap) when it is freed, but it raises its mmap threshold
to the size of each large block freed (up to 32 MB), so the next blocks of 1-32 MB
(the assembly's chunk pieces and temporaries) come from the heap, which keeps freed
memory resident.  The peak of a run then holds what was already freed: the pieces
that csr_from_pieces has placed stay resident beside the CSR rows and PETSc's copy.
`release_free_heap` (malloc_trim) hands the heap's free pages back at the points
where much has just been freed; `release_tail` drops the unused end of a buffer
allocated to an upper bound (the CSR rows before duplicates are summed).
Measured (cases/scaling_3d/punch3d_0086k.toml, 2 ranks, rank 0's peak): 1,387 MB
without, 969 MB with both (benchmarks/memory_release.py reruns the comparison).  A
fixed mmap threshold (mallopt) would do it everywhere, but cost 8-10% of the 2D
assembly time in page faults (indentation_0200k: shape functions and local matrices
4.5 s against 3.4 s).
"""

import ctypes
import ctypes.util
import mmap

MADV_DONTNEED = 4  # madvise advice (Linux): the pages are dropped, read back as zeros

_LIBC = None


def _libc():
    global _LIBC
    if _LIBC is None:
        try:
            _LIBC = ctypes.CDLL(ctypes.util.find_library("c"))
        except OSError:
            _LIBC = False
    return _LIBC


def release_free_heap():
    """Return the heap's free memory to the operating system; True if the C library
    did (glibc's malloc_trim); False where it has no such call (nothing changes)."""
    libc = _libc()
    trim = getattr(libc, "malloc_trim", None) if libc else None
    return bool(trim(0)) if trim is not None else False


def release_tail(array, start):
    """Drop the memory pages of array[start:] (a 1-D C-contiguous array; the whole pages
    inside that range only): their contents are lost, the array's size is unchanged.
    For a buffer allocated larger than needed (an upper bound) and filled to `start`.
    True if the system did; False without madvise."""
    return release_range(array, start, len(array))


def release_range(array, start, end):
    """Drop the memory pages of array[start:end] (a 1-D C-contiguous array; the whole
    pages inside that range only): their contents read as zeros afterwards, the array's
    size is unchanged.  For the part of a buffer already consumed.  True if the system
    did; False without madvise."""
    libc = _libc()
    madvise = getattr(libc, "madvise", None) if libc else None
    if madvise is None or not array.flags.c_contiguous:
        return False
    page = mmap.PAGESIZE
    begin = array.ctypes.data + int(start) * array.itemsize
    stop = array.ctypes.data + int(end) * array.itemsize
    first, last = -(-begin // page) * page, stop // page * page
    if last <= first:
        return True
    madvise.argtypes = (ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int)
    return madvise(ctypes.c_void_p(first), ctypes.c_size_t(last - first), MADV_DONTNEED) == 0
