# Strain wave gear tooth-profile design and validation pipeline.
#   make case=dca160        the main job (default case dca160); case=PATH.toml: a case file kept anywhere
#   make test               the test suite
#   make show case=NAME     the resolved case, every default written out
#   make bench              timings of the fast stages (make bench-all: with the FEA)
#   make gallery            the gear gallery (cases/gallery/) through every stage, coarse; the scale bench
# Every target bootstraps .venv (pinned versions from requirements.lock) on first use.

case ?= dca160
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat requirements.lock pyproject.toml 2>/dev/null | cksum | cut -d' ' -f1)
export PYTHONPATH := $(CURDIR)
export PYTHONHASHSEED := 0
export OMP_NUM_THREADS ?= 1

# case=NAME reads cases/NAME.toml; case=PATH.toml reads that file wherever it is (a path without spaces,
# absolute or from this directory); the results go to results/<the file's name key>/
ifneq ($(filter %.toml,$(case)),)
CASEFILE := $(case)
CASENAME := $(shell PYTHONPATH=$(CURDIR) $(PYTHON) -m casefile name $(CASEFILE))
$(if $(CASENAME),,$(error case=$(case): no case name to put its results under (the message above says why)))
RES := results/$(CASENAME)
else
RES := results/$(case)
CASEFILE := cases/$(case).toml
endif

.PHONY: all run test bench bench-all clean venv show study-run regress-update optimise gallery gallery-doc
.DEFAULT_GOAL := all

ifdef study
all: study-run
else
all: run
endif

$(STAMP): requirements.lock pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	@rm -f $(VENV)/.installed-*
	@touch $@

venv: $(STAMP)

# ---------------------------------------------------------------- the stages: conjugate, profile, backlash, mesh, fea
# Their rules are generated from the one stage graph, pipeline/run/stages.py (STAGES, COMPARE): each stage's
# prerequisites are the stages it reads and the repository modules its command imports; the designs
# run are the case's conjugate.methods. The generator needs only the standard library.
STAGES_MK := .stages.mk
$(STAGES_MK): $(wildcard $(foreach d,casefile conjugate meshing fem pipeline,$(d)/*.py $(d)/*/*.py))
	@$(PYTHON) -m pipeline.run.stages makefile > $@.tmp && mv $@.tmp $@
include $(STAGES_MK)

run: $(STAMP) $(RES)/comparison.json
	@$(PY) -m pipeline.report.summary $(CASEFILE) --out results

show: $(STAMP)
	@$(PY) -m casefile show $(CASEFILE)

# ---------------------------------------------------------------- studies (make study=NAME)
study-run: $(STAMP)
	$(PY) -m pipeline.studies.study $(study) $(if $(scheduler),--scheduler $(scheduler)) $(if $(workers),--workers $(workers))

# ---------------------------------------------------------------- design search (make optimise case=NAME [as=OUT])
optimise: $(STAMP)
	$(PY) -m pipeline.optimise $(CASEFILE) $(if $(as),--as $(as)) $(if $(scheduler),--scheduler $(scheduler)) \
	  $(if $(workers),--workers $(workers))

# ---------------------------------------------------------------- the gear gallery (pipeline/studies/gallery.py)
# every gallery gear through conjugate → profile → backlash → coarse mesh → coarse FEA of the precise design,
# then the FEA scale bench; the table in results/gallery/gallery.md (`make gallery-doc` writes it and the
# scale table into docs/validation.md). `make gallery only="g01 g05"` runs some gears.
gallery: $(STAMP)
	@st=0; $(PY) -m pipeline.studies.gallery run --out results/gallery $(if $(only),--only $(only)) || st=1; \
	  $(if $(only),,$(PY) -m pipeline.studies.gallery scale --out results/gallery || st=1;) \
	  $(PY) -m pipeline.studies.gallery table --out results/gallery; exit $$st

gallery-doc: $(STAMP)
	$(PY) -m pipeline.studies.gallery table --out results/gallery --doc docs/validation.md

# ---------------------------------------------------------------- tests, benchmarks
# two pytest workers (pytest-xdist) on the 2-core reference machine; `make test jobs=1` runs serially
jobs ?= 2
test: $(STAMP)
	$(PY) -m pytest -q $(if $(filter-out 1,$(jobs)),-n $(jobs))

bench: $(STAMP)
	$(PY) -m pipeline.qa.bench --case $(CASEFILE)

bench-all: $(STAMP) $(RES)/mesh.stamp
	$(PY) -m pipeline.qa.bench --case $(CASEFILE) --all

regress-update: $(STAMP)
	$(PY) -m pipeline.qa.regress --update --reason "$(reason)"

clean:
	rm -rf $(RES)
