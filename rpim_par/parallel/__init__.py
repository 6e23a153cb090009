"""The MPI/PETSc layer: the only package that imports mpi4py or petsc4py.

mpi4py is always imported before petsc4py (the PETSc wheel finds libmpi that way).
"""
