# Two commands set everything up on a fresh machine:
#   make demo   -- create .venv if needed, install, run the paper's example
#   make test   -- create .venv if needed, install .[dev], lint, type-check, run the tests
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
OUT    ?= out/paper

.PHONY: demo test lint typecheck pytest bench bench-analysis browser clean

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

# Headless Chromium for the test that renders report.html in a real browser (Debian's
# package; about 30 s). Installed only as root with apt-get; otherwise, or with
# NO_BROWSER=1, that one test skips and says so.
browser:
	@if [ -n "$(NO_BROWSER)" ] || command -v chromium >/dev/null 2>&1; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		echo "installing headless Chromium (Debian package) for the report rendering test"; \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
			--no-install-recommends chromium) >/dev/null 2>&1 \
			|| echo "note: could not install Chromium; the browser rendering test will skip"; \
	else echo "note: no Chromium; the browser rendering test will skip"; fi

test: lint browser pytest

bench: $(VENV)/.base-installed
	OPENBLAS_NUM_THREADS=1 $(PY) benchmarks/bench_simulate.py

# H-infinity and certificates against control.norm (needs the slycot extra) and cvxpy
bench-analysis: $(VENV)/.base-installed
	cd benchmarks && OPENBLAS_NUM_THREADS=1 ../$(PY) bench_analysis.py

clean:
	rm -rf $(VENV) out .pytest_cache .mypy_cache .ruff_cache
