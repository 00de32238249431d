# Strain wave gear tooth-profile design and validation pipeline.
#   make case=dca160        the main job (default case dca160)
#   make test               the test suite
#   make bench              timings of every stage
# Every target bootstraps .venv (pinned versions from requirements.lock) on first use.

case ?= dca160
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat requirements.lock pyproject.toml 2>/dev/null | cksum | cut -d' ' -f1)
export PYTHONPATH := $(CURDIR)
export PYTHONHASHSEED := 0
export OMP_NUM_THREADS ?= 1

RES := results/$(case)
CASEFILE := cases/$(case).toml
CASE_SRC := $(wildcard casefile/*.py)
CONJ_SRC := $(CASE_SRC) $(wildcard conjugate/*.py)

.PHONY: all run conjugate test bench clean venv
.DEFAULT_GOAL := all

all: run

$(STAMP): requirements.lock pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	@rm -f $(VENV)/.installed-*
	@touch $@

venv: $(STAMP)

# ---------------------------------------------------------------- stage 1: conjugate
CONJ_OUT := $(RES)/conjugate.stamp
$(CONJ_OUT): $(CASEFILE) $(CONJ_SRC) | $(STAMP)
	$(PY) -m conjugate $(CASEFILE) --out results
	@touch $@

conjugate: $(STAMP) $(CONJ_OUT)

# >>> PROFILE-BACKLASH (CS arc fit, tooth space, DXF, no-load backlash: issue 3)
# <<< PROFILE-BACKLASH

# >>> MESH (gmsh meshes of FS, CS, cam: issue 4)
# <<< MESH

# >>> FEA (contact FEA: issue 5)
# <<< FEA

run: conjugate

# ---------------------------------------------------------------- tests, benchmarks
test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m pipeline.bench --case $(CASEFILE)

clean:
	rm -rf $(RES)
