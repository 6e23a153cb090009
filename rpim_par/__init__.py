"""rpim_par: a meshfree (RPIM) elasticity solver on MPI ranks with PETSc."""

__version__ = "0.1.0"
