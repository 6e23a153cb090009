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
without, 969 MB with both (benchmarks/memory_release.py reruns the comparison).
`compact_heap` (the command line's default) fixes the mmap threshold at 1 MB for the
whole process, so this holds everywhere: every block of 1 MB or more goes back when
freed.  What it first cost in page faults came mostly from two things, both removed:
the Hilbert keys' whole-array temporaries (now by blocks, core/ordering.KEY_BLOCK)
and the heap's top handed back at every small free (the trim threshold, fixed with
it).  What is left: the matrix's arrays are faulted in afresh (with glibc's own
settings they can reuse freed heap), 0.8-0.9 s of the assembly at 10^6 nodes on 2 ranks.
"""

import ctypes
import ctypes.util
import mmap
import os

MADV_DONTNEED = 4  # madvise advice (Linux): the pages are dropped, read back as zeros

# glibc's mallopt parameters (malloc.h) and the settings of compact_heap (bytes):
# blocks of MMAP_THRESHOLD or more get their own mapping, returned when freed (glibc's
# own threshold starts at 128 kB and rises to each large block freed, up to 32 MB);
# the heap keeps up to TRIM_THRESHOLD free at its top (glibc's default 128 kB,
# raised to twice the mmap threshold when that moves), so that the small temporaries
# of numpy's loops are not handed back and faulted in again at every step.
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD = 1 << 20
TRIM_THRESHOLD = 32 << 20
# the user's own malloc settings (environment): compact_heap leaves them alone
GLIBC_VARIABLES = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "GLIBC_TUNABLES")
HEAP_VARIABLE = "RPIM_PAR_HEAP"  # "glibc": keep glibc's adaptive thresholds

_LIBC = None
_HEAP = "glibc's defaults"  # what compact_heap did in this process (heap_setting)


def _libc():
    global _LIBC
    if _LIBC is None:
        try:
            _LIBC = ctypes.CDLL(ctypes.util.find_library("c"))
        except OSError:
            _LIBC = False
    return _LIBC


def compact_heap(environ=os.environ):
    """Fix glibc's mmap threshold at MMAP_THRESHOLD and its trim threshold at
    TRIM_THRESHOLD for the rest of the process (call it first thing: blocks already
    in the heap stay there).  Then every block of 1 MB or more is returned to the
    system when freed, whatever was freed before it, and a rank's peak no longer
    holds what earlier stages freed.  True if set; False where the C library has no
    mallopt, or when the environment sets glibc's malloc itself or HEAP_VARIABLE is
    "glibc" (nothing changes).  Measured: benchmarks/heap_settings.py (README,
    "Memory per rank")."""
    global _HEAP
    own = [v for v in GLIBC_VARIABLES if v in environ]
    if environ.get(HEAP_VARIABLE, "").strip().lower() == "glibc" or own:
        _HEAP = f"the environment's ({', '.join(own)})" if own else f"glibc's defaults ({HEAP_VARIABLE}=glibc)"
        return False
    libc = _libc()
    mallopt = getattr(libc, "mallopt", None) if libc else None
    if mallopt is None:
        _HEAP = "the C library's (no mallopt)"
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    done = bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    if done:
        _HEAP = f"compact (mmap threshold {MMAP_THRESHOLD >> 20} MB, trim threshold {TRIM_THRESHOLD >> 20} MB)"
    return done


def heap_setting():
    """The malloc settings of this process, in words: "compact (...)" after
    compact_heap, else whose they are (for --metrics and the scaling studies)."""
    return _HEAP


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
