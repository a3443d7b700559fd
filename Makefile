# Two commands set everything up on a fresh machine:
#   make demo   -- create .venv if needed, install, run the paper's example
#   make test   -- create .venv if needed, install .[dev], lint, type-check, run the tests
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
OUT    ?= out/paper

.PHONY: demo test lint typecheck pytest bench bench-analysis clean

$(VENV)/.base-installed: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e .
	touch $@

$(VENV)/.dev-installed: pyproject.toml $(VENV)/.base-installed
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $@

demo: $(VENV)/.base-installed
	MPLBACKEND=Agg $(PY) examples/paper_figures.py --out $(OUT)

lint: $(VENV)/.dev-installed
	$(VENV)/bin/ruff check continuum_ctrl tests examples benchmarks
	$(VENV)/bin/mypy

pytest: $(VENV)/.dev-installed
	MPLBACKEND=Agg OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(PY) -m pytest -q

test: lint pytest

bench: $(VENV)/.base-installed
	OPENBLAS_NUM_THREADS=1 $(PY) benchmarks/bench_simulate.py

# H-infinity and certificates against control.norm (needs the slycot extra) and cvxpy
bench-analysis: $(VENV)/.base-installed
	cd benchmarks && OPENBLAS_NUM_THREADS=1 ../$(PY) bench_analysis.py

clean:
	rm -rf $(VENV) out .pytest_cache .mypy_cache .ruff_cache
