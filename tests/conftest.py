import os

# Keep BLAS single-threaded: tests also run two MPI ranks on two cores.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
