"""Every PETSc default of the project, in one place: the options prefix of the solver
objects and the measured GAMG and fieldsplit settings that parallel/solver.py writes
into the options database (the case file and the command line override them)."""

PREFIX = "rpim_"

# GAMG settings measured on the RPIM matrices (whose graphs are much denser than
# FEM ones; benchmarks/gamg_options.sh reruns the comparison), CG to rtol 1e-8 on
# 2 ranks: aggressive coarsening of the first level makes the coarse levels 5-25x
# sparser (45,608-node indentation: set-up 2.4 -> 0.9 s, solve 3.9 -> 1.4 s, 27 -> 30
# iterations).  Threshold 0.02 was 12% faster than 0.05 at 200,000 nodes but made
# the preconditioner indefinite at 500,000 (DIVERGED_INDEFINITE_PC), so 0.05 was
# kept; at 500,000 nodes 0.05 then failed the same way with PETSc's Chebyshev bounds
# (1.1 x the estimated largest eigenvalue); with 1.2 x it converges in 31 iterations.
# 3D keeps 0.05; 2D has 0.02 again since 2026-12-21 (GAMG_DEFAULTS_2D, below).
# Smoothing: Chebyshev/Jacobi (PETSc's GAMG default, stated for the mixed block).
GAMG_DEFAULTS = {
    "pc_gamg_threshold": 0.05,
    "pc_gamg_aggressive_coarsening": 1,
    "mg_levels_ksp_chebyshev_esteig": "0,0.1,0,1.2",
}

# 3D: unsmoothed aggregation (the tentative prolongator, no smoothing step).  A 3D
# RPIM row couples ~170-250 nodes (500-700 nonzeros); smoothing the prolongator
# multiplies that by A once more, and the Galerkin products then made coarse levels
# almost dense (punch3d_0086k: 5,292 rows of 1,035 nonzeros, 1,242 of 1,199) and
# took 60% of the run.  Measured (benchmarks/gamg_options_3d.sh,
# cases/scaling_3d/punch3d_0086k.toml, 83,703 DOFs, 2 ranks, the quieter of two
# interleaved runs each): smoothed aggregation 28 iterations, set-up 18.6 s + solve
# 12.6 s, peak 1,111 MB per rank; unsmoothed 47 iterations, 3.8 s + 17.6 s, 1,008 MB
# (coarse levels of 189 and 111 nonzeros per row); unsmoothed with 4 Chebyshev
# sweeps 38 iterations, 3.5 s + 23.2 s.  One local symmetric SOR sweep instead of
# Chebyshev/Jacobi: 34 iterations, 2.8 s + 12.9 s at 83,703 DOFs (Chebyshev in the
# same series 47, 4.0 s + 20.1 s), but at 1,085,379 DOFs (punch3d_1000k) 47
# iterations and 241.8 s of solve against Chebyshev's 63 and 193.9 s: the sweep is
# not vectorised and costs ~10 MatMults per iteration there, so Chebyshev stays.
# Also ties at 83,703 DOFs (the quieter of two runs, the default in the same series
# 47 iterations, 3.00 s + 15.26 s): no aggressive coarsening of the first level, 45,
# 3.35 s + 15.54 s (a first coarse level of 20,592 rows against 5,292); one Chebyshev
# sweep per level, 67, 2.93 s + 14.64 s.  The threshold (the faster of two runs each,
# set-up + solve): 0.05 47 iterations 20.9 s; 0.01 53, 24.3 s; 0.1 54-55, 22.3 s; 0.2
# 83-84, 42.2 s.
# 2D keeps smoothed aggregation (unsmoothed: 71 against 30 iterations, solve 7.7 s
# against 1.4 s on the 45k-node indentation).  The 3D mixed solve keeps the 2D
# settings (smoothed aggregation) on its displacement block: cases/indentation_3d.toml
# (2 ranks) at 31,509 nodes (h0, slope, h_max over 3) 71 FGMRES iterations, set-up +
# solve 69.7 s, peak 1,844 / 1,797 MB per rank smoothed; 106, 65.2 s, 1,490 / 1,522 MB
# unsmoothed; at 71,403 nodes (over 4) 67, 202.6 s, 2,785 / 2,867 MB smoothed; 119,
# 235.0 s, 2,388 / 2,446 MB unsmoothed: fewer iterations, which stay bounded under
# refinement, for ~17% more memory.  W-cycles on that block do not pay (10,174
# nodes: 164 against 173 iterations, solve 42.1 against 40.3 s): the outer
# iterations come from the Schur-complement approximation, not from this block.
# Unsmoothed aggregation with W-cycles (the single-field 3D settings) on this block,
# 2026-12-20, 2 ranks: 481 / 140 / 88 / 85 / 88 / 102 iterations at 1,622 ... 231,354
# nodes (postprocess/results/indentation_3d/convergence_unsmoothed_w.csv); at 71,403
# nodes 64.1 s and 2,453 / 2,355 MB against smoothed V-cycles' 67 iterations, 72.7 s,
# 2,763 / 2,704 MB; and it fits at 231,354 nodes (8,957 / 8,980 MB) where smoothed
# aggregation was killed at 12.2 GB on one rank.  But it is not robust in the rank
# count: at 10,174 nodes on 4 ranks it does not converge (2,000 iterations; also with
# Chebyshev bounds 1.5 x 20-iteration estimates), where smoothed V-cycles take 252,
# unsmoothed V-cycles 161 and smoothed W-cycles 347.  So the default stays, and the
# largest level is run with -rpim_fieldsplit_u_pc_gamg_agg_nsmooths 0
# -rpim_fieldsplit_u_pc_mg_cycle_type w (README, "3D solids").
# W-cycles in 3D: the unsmoothed hierarchy's coarse corrections are weak, and a
# second visit of each coarse level costs little next to the fine level (the first
# coarse level of punch3d_1000k has 1.9% of its nonzeros).  Measured, 2 ranks, CG to
# rtol 1e-8 (interleaved runs; seconds vary +-30% here): punch3d_0240k V 49
# iterations, solve 32.9 / 39.3 / 50.6 s; W 33, 25.6 / 26.3 / 29.0 s, the same
# force to 1e-8; punch3d_1000k V 63, 262 s; W 37, 177 s (matvec 0.60 s in both
# states), set-up unchanged.  Also at punch3d_0240k: W with one Chebyshev sweep 48
# iterations, 25.3 s (a tie); V with one sweep 66, 38.9 s; the matrix marked SPD
# (CG eigenvalue estimates) 49, 36.9 s; no squared graph for the aggressive level
# 53, 45.5 s; W with pc_gamg_coarse_eq_limit 2000 / 5000 (4 / 3 levels instead of 8)
# 33 iterations, 29.6 / 28.2 s: ties.
GAMG_DEFAULTS_3D = {**GAMG_DEFAULTS, "pc_gamg_agg_nsmooths": 0, "pc_mg_cycle_type": "w"}

# 2D single-field: the aggressive first level coarsened by MIS-2 on the graph of A
# instead of MIS on its square (PETSc's default, kept in 3D, where no squared graph
# took 53 against 49 iterations above, and on the mixed system's displacement block,
# where it took 58 against 48 FGMRES iterations, 4.0-4.3 s against 4.5-6.3 s of solve,
# with the same memory: indentation_0050k_nu4999, 2 ranks).  The square of an RPIM
# graph (~60 neighbours per node) is large, and in parallel each rank also squares its
# ghost rows.  Measured, benchmarks/gamg_memory.py (results/gamg_memory.csv),
# scaling/indentation_1000k, peak resident memory summed over ranks and (iterations):
# 1 rank 4,440 -> 4,159 MB (29 -> 30); 2 ranks 6,119 -> 5,594 MB (28 -> 31), set-up
# 33.2 -> 25.9 s, solve 28.9 -> 23.3 s; 8 ranks 8,046 -> 7,474 MB (29 -> 31); at
# 200,000 nodes on 2 ranks 1,594 -> 1,452 MB (29 -> 30), set-up 5.6 -> 4.6 s; at
# 50,002 nodes a tie (32 -> 33 iterations, 1.3 s of set-up and of solve either way).
# And a drop threshold of 0.02 in 2D (with MIS-2 on the graph and the 1.2 x Chebyshev
# bounds; 0.05 before, from the squared-graph days when 0.02 went indefinite at
# 500,000 nodes): measured 2026-12-21 (benchmarks/gamg_options.sh's table, 2 ranks,
# set-up + solve): 1000k 31 iterations either way, 18.98 / 19.66 s against 31.62 /
# 27.77 s for 0.05, largest peak 2,465 / 2,469 against 2,705 / 2,851 MB; 500k 33
# against 30 iterations, 12.05 / 9.34 s against 14.02 / 13.19 s; 12k-200k 2-4 more
# iterations, 0.31-4.29 s against 0.37-5.16 s.
GAMG_DEFAULTS_2D = {**GAMG_DEFAULTS, "pc_gamg_aggressive_square_graph": False, "pc_gamg_threshold": 0.02}


# Options of the PETSc objects that PETSc makes itself, without our prefix: GAMG's
# coarse operators (P^T A P) and smoothed prolongators are matrix products, and a
# product keeps its intermediate data (the local A P, the other ranks' rows of P) for
# a later recomputation unless -mat_product_clear.  GAMG recomputes them only when it
# reuses its interpolation on a new matrix (the Newton loop), and then builds the
# products afresh.  Measured, scaling/indentation_0200k on 2 ranks: resident memory
# added by the GAMG set-up 411 / 420 -> 207 / 189 MB per rank, peak 961 / 956 ->
# 785 / 809 MB, set-up 3.2 / 3.1 s, the same 29 iterations and force to 1e-9.
# (-matptap_via allatonce also saves memory, +180 MB, but its set-up took 18.4 s;
# at 10^6 nodes on 2 ranks allatonce_merged: peaks 1,805 / 1,819 against 1,955 /
# 1,953 MB, set-up 18.8 against 5.6 s, README "Memory per rank": an option only.)
# Set only when a GAMG preconditioner is configured (otherwise PETSc reports them unused).
UNPREFIXED_DEFAULTS = {"mat_product_clear": True}


def gamg_defaults(dim):
    """The GAMG defaults of a problem in `dim` dimensions (2 or 3)."""
    return GAMG_DEFAULTS_3D if dim == 3 else GAMG_DEFAULTS_2D


# The mixed u-p system of the projected formulation (parallel/mixed.py): FGMRES +
# PCFIELDSPLIT Schur, upper block-triangular factorisation, one GAMG V-cycle on the
# displacement block (Chebyshev/Jacobi, 3 sweeps per level, the single-field GAMG
# settings, the rigid-body modes, block size dim), Jacobi on the scaled pressure mass
# approximating the Schur complement (mixed.schur_preconditioner).  Measured by
# benchmarks/mixed_preconditioners.py (2 ranks, nu = 0.4999 indentation family, rtol
# 1e-8; benchmarks/results/mixed_preconditioners.csv, README "Scaling study"): 50,002
# nodes 46 outer iterations, 8.7 s of solver, against 12.9 s for the nested inner GMRES
# to 1e-3 used before (7 outer, ~50 V-cycles each; 199,997 nodes: 28.0 s against 59.0 s);
# 2 sweeps 58 iterations, 8.2 s (a tie within this machine's noise; 3 needs fewer);
# lower triangular as fast as upper; full factorisation 35 iterations of two V-cycles,
# 10.1 s; diagonal 82, 11.2 s.  FGMRES (right preconditioning: rtol on the true residual)
# also accepts an inner Krylov solve from the command line.  Classical Gram-Schmidt
# refined when needed: without, the Lame case (231 nodes, nu = 0.4999, rtol 1e-12)
# loses orthogonality at a residual of 1e-11 and takes 216 iterations, with it 96.
# The displacement block keeps the 0.05 drop threshold and the squared graph (not the
# 2D single-field 0.02 and MIS-2): measured 2026-12-22, 2 ranks, nu = 0.4999
# (benchmarks/mixed_preconditioners.py --variants upper_vcycle_3
# upper_vcycle_3_threshold_0.02 upper_vcycle_3_threshold_0.02_mis2 ...;
# benchmarks/results/mixed_threshold.csv), outer iterations and solver seconds in the
# same series: 200k 44 / 20.9 s, 0.02 52 / 19.7 s, 0.02 with MIS-2 64 / 20.7 s; 500k
# 43 / 56.9 s, 50 / 51.6 s, 61 / 57.3 s (peak +30 and +100 MB): within this machine's
# +-10%, more iterations for the same time (an earlier series that day, on a busier
# machine, had 0.02 at 24.7 against 31.1 s at 200k; 0.1: 37 iterations, 30.9 s).
MIXED_DEFAULTS = {
    "ksp_type": "fgmres",
    "ksp_gmres_restart": 200,
    "ksp_orthogonalization_cgs_refinement_type": "refine_ifneeded",
    "pc_type": "fieldsplit",
    "pc_fieldsplit_type": "schur",
    "pc_fieldsplit_schur_fact_type": "upper",
    "fieldsplit_u_ksp_type": "preonly",
    "fieldsplit_u_pc_type": "gamg",
    **{"fieldsplit_u_" + k: v for k, v in GAMG_DEFAULTS.items()},
    "fieldsplit_u_mg_levels_ksp_type": "chebyshev",
    "fieldsplit_u_mg_levels_ksp_max_it": 3,
    "fieldsplit_u_mg_levels_pc_type": "jacobi",
    "fieldsplit_p_ksp_type": "preonly",
    "fieldsplit_p_pc_type": "jacobi",
}
