"""Performance figures of a run, for scaling studies (`--metrics FILE`).

- peak resident memory of every rank, and the pages it shares with other processes;
- the throughput of one stiffness MatMult (best of a few, in GB/s of the bytes
  it must move);
- a model of the bytes one CG + GAMG iteration must move: the operator and the
  transfer operators of every level touched by the V-cycle, and the vectors the
  smoothers stream (an SOR sweep is symmetric: two passes over the matrix).
  Divided by a measured memory bandwidth it gives the lower bound of the solve
  time (postprocess/scaling.py compares the two).

Bytes of a MatMult y = A x on an AIJ matrix with nnz nonzeros and n rows:
8 nnz (values) + 4 nnz (column indices) + 4 n (row starts) + 8 n (y) + 8 n (x,
read once at best) = 12 nnz + 20 n.
"""

import numpy as np

from . import comm
from .comm import COMM
from .petsc import init


def peak_rss_mb():
    """Peak resident set size of every rank (list, MB), on every rank."""
    return COMM.allgather(comm.peak_rss_mb())


def peak_after_stage_mb():
    """{stage: [peak resident memory of every rank when the stage ended (MB)]}, in
    the order the stages ran (collective): the stage where a rank's peak grows is
    the one that needed the memory."""
    per_rank = COMM.allgather(dict(comm.PEAK_AFTER_STAGE))
    return {name: [r.get(name, 0.0) for r in per_rank] for name in per_rank[0]}


def memory_figures():
    """{peak_rss_mb, peak_after_stage_mb, resident_after_stage_mb, shared_mb} of every
    rank (collective); shared_mb: the resident pages each rank shares with other
    processes at the end of the run (comm.shared_mb)."""
    return {"peak_rss_mb": peak_rss_mb(), "peak_after_stage_mb": peak_after_stage_mb(),
            "resident_after_stage_mb": resident_after_stage_mb(), "shared_mb": COMM.allgather(comm.shared_mb())}


def resident_after_stage_mb():
    """{stage: [resident memory of every rank when the stage ended (MB)]}: what each
    rank still holds after each stage (peak_after_stage_mb: the most it held)."""
    per_rank = COMM.allgather(dict(comm.RESIDENT_AFTER_STAGE))
    return {name: [r.get(name) for r in per_rank] for name in per_rank[0]}


def rank_holdings(owned_nodes, ghost_nodes, units, arrays, A, support_nodes=None, counts=None):
    """What each rank holds (collective; a list, one dict per rank): its owned nodes,
    its ghost nodes (nodes another rank owns that its matrix rows couple to; the
    off-rank columns / dim: in the mixed u-p matrix pressures count too), its
    integration units, the nodes its supports can reach (its k-d tree's), and the
    bytes of its big structures: `arrays` {name: list of
    numpy arrays, or their bytes already counted} and the matrix A (its allocated nonzeros' values and column indices,
    and two row starts per row: the diagonal and off-diagonal blocks); counts: more
    {name: int} (the driver's: the nodes held in the partition stage, the ghost
    layer's rings)."""
    int_bytes = np.dtype(init().IntType).itemsize
    mine = {"owned_nodes": int(owned_nodes), "ghost_nodes": int(ghost_nodes), "integration_units": int(units),
            "support_nodes": None if support_nodes is None else int(support_nodes),
            "bytes": {name: int(parts if isinstance(parts, int) else sum(a.nbytes for a in parts if a is not None))
                      for name, parts in arrays.items()}}
    mine.update({name: int(v) for name, v in (counts or {}).items()})
    info = A.getInfo(A.InfoType.LOCAL)  # a matrix on split arrays reports none allocated: its used are
    allocated = max(info["nz_allocated"], info["nz_used"])
    mine["bytes"]["matrix"] = int((8 + int_bytes) * allocated + 2 * int_bytes * A.getLocalSize()[0])
    return COMM.allgather(mine)


def _sizes(M):
    info = M.getInfo(M.InfoType.GLOBAL_SUM)
    return int(M.getSize()[0]), int(info["nz_used"])


def matmult_bytes(rows, nonzeros):
    """Bytes one AIJ MatMult must move (see the module docstring)."""
    return 12 * nonzeros + 20 * rows


def matvec_throughput(A, repeats=10):
    """{'seconds', 'bytes', 'gbytes_per_second'} of one MatMult of A (best of
    `repeats`, all ranks synchronised; collective)."""
    PETSc = init()
    x, y = A.createVecs()
    x.set(1.0)
    A.mult(x, y)  # warm-up (ghost scatter set-up)
    best = np.inf
    for _ in range(repeats):
        COMM.Barrier()
        t0 = PETSc.Log.getTime()
        A.mult(x, y)
        COMM.Barrier()
        best = min(best, PETSc.Log.getTime() - t0)
    x.destroy()
    y.destroy()
    rows, nnz = _sizes(A)
    nbytes = matmult_bytes(rows, nnz)
    return {"seconds": float(best), "bytes": int(nbytes), "gbytes_per_second": float(nbytes / best / 1e9)}


def solve_model(ksp):
    """Bytes one Krylov iteration moves with a (G)AMG cycle: the outer MatMult and
    4 vector streams of the Krylov method, and on every level but the coarsest
    (smoother iterations down + up) x (MatMult, two for a symmetric SOR sweep, + 4
    vector streams: Chebyshev update and Jacobi scaling) + 1 residual MatMult + restriction and interpolation; the
    coarsest level counts one MatMult.  A V-cycle visits each level once, a W-cycle
    the k-th below the finest 2**k times.  Returns {'bytes_per_iteration', 'levels':
    [{'rows', 'nonzeros'}, ... finest first]}; for another preconditioner the outer
    part only."""
    PETSc = init()
    A = ksp.getOperators()[0]
    rows, nnz = _sizes(A)
    total = matmult_bytes(rows, nnz) + 4 * 8 * rows
    levels = [{"rows": rows, "nonzeros": nnz}]
    pc = ksp.getPC()
    if pc.getType() not in (PETSc.PC.Type.GAMG, PETSc.PC.Type.MG):
        return {"bytes_per_iteration": int(total), "levels": levels}
    n_levels = pc.getMGLevels()
    w_cycle = PETSc.Options().getString((ksp.getOptionsPrefix() or "") + "pc_mg_cycle_type", "v").lower() == "w"
    levels = []
    for level in range(n_levels - 1, -1, -1):  # PETSc numbers the coarsest 0
        smoother = pc.getMGSmoother(level)
        op = smoother.getOperators()[0]
        n_l, nnz_l = _sizes(op)
        levels.append({"rows": n_l, "nonzeros": nnz_l})
        visits = 2 ** (n_levels - 1 - level) if w_cycle else 1
        if level == 0:
            total += visits * matmult_bytes(n_l, nnz_l)
            continue
        its = smoother.getTolerances()[3]
        sweep = matmult_bytes(n_l, nnz_l)
        if smoother.getPC().getType() == PETSc.PC.Type.SOR:  # symmetric: forward and back
            sweep *= 2
        total += visits * (2 * its * sweep + matmult_bytes(n_l, nnz_l) + 2 * its * 4 * 8 * n_l)
        P = pc.getMGInterpolation(level)
        p_rows, p_nnz = _sizes(P)
        total += visits * 2 * matmult_bytes(p_rows, p_nnz)
    return {"bytes_per_iteration": int(total), "levels": levels}
