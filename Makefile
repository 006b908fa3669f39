# parsph: two commands do all the set-up.
#   make run    installs what is missing, then runs the built-in default scene on 2 ranks
#   make test   installs what is missing, then runs every test (serial, then under mpirun)
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
NP ?= 2
# mpirun as root needs OpenMPI's explicit consent; harmless for other users
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
# OpenMPI: no busy polling on an oversubscribed node, no shared-memory warnings in containers
MPIRUN ?= $(shell command -v mpirun.openmpi || command -v mpirun)
MPIFLAGS ?= --oversubscribe --mca rmaps_base_oversubscribe 1
TEST_TIMEOUT ?= 2400
MPI_TEST_TIMEOUT ?= 900
# rank independence at -n 8: hydro + gravity, tree gravity, block steps, a shock with conductivity
# -n 3: the files whose results depend on how the ranks split (the bench's byte
# accounting and the preparation cache are covered at -n 2 and 4)
MPI3_FILES ?= test_rank_independence.py test_pair_terms_mpi.py test_io_mpi.py test_domains.py \
  test_memory_per_rank.py
RANKS8_CASES ?= test_bitwise_across_rank_counts and (cold_evrard or plummer_relative or evrard_block or sedov_block or noh_conductivity or evrard_gradh)

.PHONY: setup run test test-serial test-mpi test-slurm slurm-packages warmup bench clean

setup:
	@bash tools/setup.sh

warmup: setup
	@$(VENV)/bin/parsph warmup

run: setup warmup
	$(MPIRUN) $(MPIFLAGS) -n $(NP) $(VENV)/bin/parsph run $(SCENE) --out runs/$(or $(SCENE),default) --overwrite

test: setup warmup slurm-packages test-serial test-mpi

# Debian's Slurm for tests/test_slurm.py (root and apt only; the test is skipped otherwise)
slurm-packages:
	@bash tools/slurm_packages.sh

test-slurm: setup warmup slurm-packages
	timeout $(TEST_TIMEOUT) $(PY) -m pytest -q -s tests/test_slurm.py

test-serial:
	timeout $(TEST_TIMEOUT) $(PY) -m pytest -q

test-mpi:
	@for n in 2 4; do \
	  echo "== pytest under mpirun -n $$n"; \
	  timeout $(MPI_TEST_TIMEOUT) $(MPIRUN) $(MPIFLAGS) -n $$n $(PY) -m pytest -q --with-mpi \
	    -m "mpi" -p no:cacheprovider tests/mpi || exit $$?; \
	done
	@echo "== pytest under mpirun -n 3 (an odd split): rank independence, domains, I/O, memory"
	timeout $(MPI_TEST_TIMEOUT) $(MPIRUN) $(MPIFLAGS) -n 3 $(PY) -m pytest -q --with-mpi \
	  -m "mpi" -p no:cacheprovider $(addprefix tests/mpi/,$(MPI3_FILES))
	@echo "== pytest under mpirun -n 8 (oversubscribed): the key cases of rank independence"
	timeout $(MPI_TEST_TIMEOUT) $(MPIRUN) $(MPIFLAGS) -n 8 $(PY) -m pytest -q --with-mpi \
	  -m "mpi" -p no:cacheprovider tests/mpi/test_rank_independence.py \
	  -k "$(RANKS8_CASES)"

bench: setup warmup
	$(VENV)/bin/parsph bench

clean:
	rm -rf runs .pytest_cache
	find . -name __pycache__ -prune -exec rm -rf {} +
