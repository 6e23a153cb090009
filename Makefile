# rpim_par: set-up, run and test.  Every target depends on `setup`, which is
# idempotent: each step leaves a stamp in .venv/.stamps and is skipped when done.
#
#   make run    set up, then run the main case on 2 MPI ranks
#   make test   set up, then run the whole test suite (serial and 2-rank parts)

SHELL       := /bin/bash
PYTHON      ?= python3
VENV        := $(CURDIR)/.venv
PY          := $(VENV)/bin/python
PIP         := $(PY) -m pip --disable-pip-version-check
STAMPS      := .venv/.stamps
NP          ?= 2
CASE        ?= cases/indentation.toml

PETSC_VERSION    := 3.26.1
PETSC4PY_VERSION := 3.26.1
PETSC_CONFIGURE_OPTIONS := --with-cuda=0 --with-debugging=0 --with-fc=0 --with-x=0 \
                           COPTFLAGS=-O3 CXXOPTFLAGS=-O3

export PETSC_CONFIGURE_OPTIONS

.PHONY: setup run test clean-venv

setup: $(STAMPS)/package $(STAMPS)/kernels

# 1. BLAS/LAPACK from Debian (PETSc links them; skipped when present).
$(STAMPS)/system:
	@if ! dpkg -s libopenblas-dev >/dev/null 2>&1; then \
	    echo "[setup] installing libopenblas-dev (Debian)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libopenblas-dev pkg-config; \
	fi
	@$(PYTHON) -m venv $(VENV)
	@mkdir -p $(STAMPS) && touch $@

# 2. MPI from the `mpich` wheel (ships mpicc, mpiexec and libmpi.so.12 for the mpi4py wheel).
$(STAMPS)/mpi: $(STAMPS)/system
	@echo "[setup] python build tools, MPI, numpy"
	@$(PIP) install -q --upgrade pip setuptools wheel
	@$(PIP) install -q mpich mpi4py numpy cython
	@touch $@

# 3. PETSc from source (10-30 min the first time; pip caches the wheel afterwards).
$(STAMPS)/petsc: $(STAMPS)/mpi
	@echo "[setup] building PETSc $(PETSC_VERSION) (takes 10-30 minutes the first time)"
	@MPICC=$(VENV)/bin/mpicc MPICXX=$(VENV)/bin/mpicxx \
	    $(PIP) install -q petsc==$(PETSC_VERSION)
	@echo "[setup] building petsc4py $(PETSC4PY_VERSION)"
	@MPICC=$(VENV)/bin/mpicc MPICXX=$(VENV)/bin/mpicxx \
	    $(PIP) install -q --no-build-isolation petsc4py==$(PETSC4PY_VERSION)
	@$(PY) -c "import mpi4py.MPI, petsc4py.PETSc" || { echo "[setup] petsc4py does not import"; exit 1; }
	@touch $@

# 4. The package itself, editable, with its test extra.  Re-run when pyproject changes.
$(STAMPS)/package: $(STAMPS)/petsc pyproject.toml
	@echo "[setup] installing rpim_par (editable)"
	@$(PIP) install -q -e '.[test]'
	@touch $@

# 5. The compiled kernels built ahead of time for this CPU (rpim_par/core/aot_kernels.py:
# no numba import in a run); rebuilt when their sources
# change.  A failed build is reported and the just-in-time kernels are used.
KERNEL_SOURCES := $(addprefix rpim_par/core/,shape_kernel.py shape_kernel_abi.py support_kernel.py product_kernel.py \
                    summation_kernel.py operator_kernel.py grid_kernel.py lazy_jit.py aot_kernels.py)
$(STAMPS)/kernels: $(STAMPS)/package $(KERNEL_SOURCES)
	@$(PY) -m rpim_par.core.aot_kernels || true
	@touch $@

# the paper's model as the paper solved it, then the locking-free variant (issue #4)
run: setup
	@$(VENV)/bin/mpiexec -n $(NP) $(PY) -m rpim_par $(CASE)
	@if [ "$(CASE)" = "cases/indentation.toml" ]; then \
	    echo; echo "=== locking-free run of the same model: cases/indentation_projected.toml"; \
	    $(VENV)/bin/mpiexec -n $(NP) $(PY) -m rpim_par cases/indentation_projected.toml; fi

test: setup
	@$(PY) -m pytest -q tests

clean-venv:
	rm -rf $(VENV)
