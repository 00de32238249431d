# Strain wave gear tooth-profile design and validation pipeline.
#   make case=dca160        the main job (default case dca160)
#   make test               the test suite
#   make bench              timings of the fast stages (make bench-all: with the FEA)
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
CONJ_SRC := $(CASE_SRC) $(addprefix conjugate/,__main__.py curves.py dca.py neutral.py kinematics.py envelope.py \
	continuation.py branches.py zones.py solver.py output.py plots.py)

.PHONY: all run conjugate test bench bench-all clean venv study-run regress-update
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

# ---------------------------------------------------------------- stage 1: conjugate
CONJ_OUT := $(RES)/conjugate.stamp
$(CONJ_OUT): $(CASEFILE) $(CONJ_SRC) | $(STAMP)
	$(PY) -m conjugate $(CASEFILE) --out results
	@touch $@

conjugate: $(STAMP) $(CONJ_OUT)

# >>> PROFILE-BACKLASH (CS arc fit, tooth space, DXF, no-load backlash: issue 3)
PROFILE_SRC := $(CASE_SRC) conjugate/arcfit.py conjugate/toothspace.py conjugate/cs_profile.py \
	conjugate/dxf.py conjugate/curves.py conjugate/dca.py conjugate/neutral.py
BACKLASH_SRC := $(PROFILE_SRC) conjugate/distance.py conjugate/backlash.py conjugate/backlash_stage.py \
	conjugate/kinematics.py conjugate/neutral.py
PROFILE_OUT := $(RES)/profile.stamp
BACKLASH_OUT := $(RES)/backlash.stamp
$(PROFILE_OUT): $(CONJ_OUT) $(CASEFILE) $(PROFILE_SRC) | $(STAMP)
	$(PY) -m conjugate.cs_profile $(CASEFILE) --out results
	@touch $@
$(BACKLASH_OUT): $(PROFILE_OUT) $(CASEFILE) $(BACKLASH_SRC) | $(STAMP)
	$(PY) -m conjugate.backlash_stage $(CASEFILE) --out results
	@touch $@
.PHONY: profile backlash
profile: $(STAMP) $(PROFILE_OUT)
backlash: $(STAMP) $(BACKLASH_OUT)
# <<< PROFILE-BACKLASH

# >>> MESH (gmsh meshes of FS, CS, cam: issue 4)
# meshes of both designs: results/$(case)/<method>/mesh/{model.msh,teeth.json,quality.json,*.png}
MESH_SRC := $(CASE_SRC) $(wildcard meshing/*.py) conjugate/curves.py conjugate/dca.py conjugate/kinematics.py \
	conjugate/neutral.py conjugate/toothspace.py conjugate/arcfit.py
MESH_METHODS := precise approximate   # the CLI meshes the case's conjugate.methods
MESH_PROFILES := $(foreach m,$(MESH_METHODS),$(RES)/$(m)/cs_profile.json)
MESH_OUT := $(RES)/mesh.stamp
# the profile stamp guarantees the cs_profile.json files; when they exist they are real prerequisites
$(MESH_OUT): $(PROFILE_OUT) $(wildcard $(MESH_PROFILES)) $(CASEFILE) $(MESH_SRC) | $(STAMP)
	$(PY) -m meshing $(CASEFILE) --out results
	@touch $@
.PHONY: mesh
mesh: $(STAMP) $(MESH_OUT)
# <<< MESH

# >>> FEA (contact FEA: issue 5)
# results/$(case)/<method>/fea/{summary.json,assembly.vtu,load.vtu,*.png} from the mesh stage's model.msh
FEA_SRC := $(CASE_SRC) $(wildcard fem/*.py) conjugate/kinematics.py conjugate/neutral.py
FEA_METHODS ?= $(if $(MESH_METHODS),$(MESH_METHODS),precise approximate)
FEA_OUT := $(RES)/fea.stamp
# the designs are independent: one process per design, in parallel (one core each)
$(FEA_OUT): $(RES)/mesh.stamp $(CASEFILE) $(FEA_SRC) | $(STAMP)
	@pids=""; for m in $(FEA_METHODS); do \
	  $(PY) -m fem $(CASEFILE) --out results --method $$m & pids="$$pids $$!"; done; \
	  st=0; for p in $$pids; do wait $$p || st=1; done; exit $$st
	@touch $@
.PHONY: fea
fea: $(STAMP) $(FEA_OUT)
# <<< FEA

# ---------------------------------------------------------------- comparison, the whole job
COMPARE_OUT := $(RES)/comparison.json
$(COMPARE_OUT): $(CONJ_OUT) $(BACKLASH_OUT) $(FEA_OUT) pipeline/compare.py pipeline/metrics.py | $(STAMP)
	$(PY) -m pipeline.compare $(CASEFILE) --out results > /dev/null
	@echo "[compare] $(RES)/comparison.md"

run: $(STAMP) $(COMPARE_OUT)
	@$(PY) -m pipeline.summary $(CASEFILE) --out results

# ---------------------------------------------------------------- studies (make study=NAME)
study-run: $(STAMP)
	$(PY) -m pipeline.study $(study) $(if $(scheduler),--scheduler $(scheduler)) $(if $(workers),--workers $(workers))

# ---------------------------------------------------------------- design search (make optimise case=NAME [as=OUT])
.PHONY: optimise
optimise: $(STAMP)
	$(PY) -m pipeline.optimise $(CASEFILE) $(if $(as),--as $(as)) $(if $(scheduler),--scheduler $(scheduler)) \
	  $(if $(workers),--workers $(workers))

# ---------------------------------------------------------------- tests, benchmarks
test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m pipeline.bench --case $(CASEFILE)

bench-all: $(STAMP) $(MESH_OUT)
	$(PY) -m pipeline.bench --case $(CASEFILE) --all

regress-update: $(STAMP)
	$(PY) -m pipeline.regress --update

clean:
	rm -rf $(RES)
