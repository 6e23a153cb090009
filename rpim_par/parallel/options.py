"""Every PETSc default of the project, in one place: the options prefix of the solver
objects and the measured GAMG and fieldsplit settings that parallel/solver.py writes
into the options database (the case file and the command line override them)."""

PREFIX = "rpim_"

# GAMG settings measured on the RPIM matrices (whose graphs are much denser than
# FEM ones; benchmarks/gamg_options.sh reruns the comparison), CG to rtol 1e-8 on
# 2 ranks: aggressive coarsening of the first level makes the coarse levels 5-25x
# sparser (45,608-node indentation: set-up 2.4 -> 0.9 s, solve 3.9 -> 1.4 s, 27 -> 30
# iterations).  Threshold 0.02 was 12% faster than 0.05 at 200,000 nodes but made
# the preconditioner indefinite at 500,000 (DIVERGED_INDEFINITE_PC): 0.05 it is.
# At 500,000 nodes 0.05 failed the same way with PETSc's Chebyshev bounds (1.1 x
# the estimated largest eigenvalue); with 1.2 x it converges in 31 iterations.
# Smoothing: Chebyshev/Jacobi (PETSc's GAMG default, stated for the mixed block).
GAMG_DEFAULTS = {
    "pc_gamg_threshold": 0.05,
    "pc_gamg_aggressive_coarsening": 1,
    "mg_levels_ksp_chebyshev_esteig": "0,0.1,0,1.2",
}

# The mixed u-p system of the projected formulation (parallel/mixed.py): FGMRES +
# PCFIELDSPLIT Schur, inner GMRES to 1e-3 on the displacement block (FGMRES outside;
# measured 9-12 outer iterations on Lame for nu 0.3..0.49999, preonly GAMG: 72-221)
# with the single-field GAMG settings and the three rigid-body modes also in
# axisymmetry (measured on quadtree-node indentations, nu = 0.4999, 2 ranks: 11,777
# nodes 12.3 s vs 87 s with the SOR smoothing and axial-only modes used before, which
# failed in PCSetUp with the three modes; the outer iterations are unchanged, 12);
# Jacobi on the pressure Schur approximation.
MIXED_DEFAULTS = {
    "ksp_type": "fgmres",
    "ksp_gmres_restart": 200,
    "pc_type": "fieldsplit",
    "pc_fieldsplit_type": "schur",
    "pc_fieldsplit_schur_fact_type": "full",
    "fieldsplit_u_ksp_type": "gmres",
    "fieldsplit_u_ksp_rtol": 1e-3,
    "fieldsplit_u_pc_type": "gamg",
    **{"fieldsplit_u_" + k: v for k, v in GAMG_DEFAULTS.items()},
    "fieldsplit_u_mg_levels_ksp_type": "chebyshev",
    "fieldsplit_u_mg_levels_pc_type": "jacobi",
    "fieldsplit_p_ksp_type": "preonly",
    "fieldsplit_p_pc_type": "jacobi",
}
