# fiberdem: `make test` (set-up + pytest), `make study` (the cross-validation study), `make bench`.
# On a fresh Debian machine every target does its own set-up: the virtual environment .venv/, the
# package, and LIGGGHTS and YADE from Debian (as root; otherwise the exact command is printed).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: help setup engines test test-fast test-bounds mutation study bench clean-results reference-inputs

help:  ## list the targets
	@grep -hE '^[a-zA-Z0-9_.-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | sort

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test,study,engines]'
	touch $@

setup: $(STAMP) engines  ## virtual environment, package, engines; the native kernels compiled into their cache
	@$(VENV)/bin/fiberdem warmup

engines:  ## install LIGGGHTS and YADE from Debian when missing (as root)
	@bash scripts/install_engines.sh

# the suite in one pytest-xdist worker per core (tests/conftest.py keeps a module's tests, and the
# tests of the shared quick study, in one worker, and orders the groups: the study's first);
# PYTEST_JOBS=1: in one process
PYTEST_JOBS ?= $(NPROC)
PYTEST_N = $(if $(filter-out 0 1,$(PYTEST_JOBS)),-n $(PYTEST_JOBS) --dist loadgroup --no-loadscope-reorder)

test: setup  ## run the whole test suite (engine tests included; PYTEST_JOBS=N workers, default one per core; the bounds' sweep: make test-bounds)
	$(PY) -m pytest -q $(PYTEST_N) -m "not bounds"

test-bounds: setup  ## every documented bound of every benchmark run once (about 20 min)
	$(PY) -m pytest -q $(PYTEST_N) -m bounds

test-fast: $(STAMP)  ## the native-engine tests only
	$(PY) -m pytest -q -m "not liggghts and not yade and not lammps and not slow"

mutation: setup  ## the mutation check: each deliberate bug of tests/mutation.py in a clean copy, killed or survived (not part of test)
	$(PY) tests/mutation.py

# ==== The study: a DAG of file targets ============================================================
# raw case files -> tables -> figures -> reports; every file is made by one rule, raw results are
# never edited, only derived from. The layout is fiberdem/paths.py's (tests/test_study.py checks that
# the two agree):
#   $(STUDY)/engines/<engine>.status    engine availability; rewritten only when it changes
#   $(STUDY)/raw/<sweep>/<variant>/*.json one file per finished case (the unit of work)
#   $(STUDY)/raw/<sweep>/<engine>.done  stamp: every case of the sweep in that engine has its file
#   $(STUDY)/tables/*.csv  $(STUDY)/figures/*.png  $(STUDY)/reports/*.html
# STUDY is results/ for the full study and results/quick/ for QUICK=1, so the two never mix.
# A rerun skips finished cases (an interrupted sweep resumes). A case's id hashes its resolved
# parameters, so a changed sweep, default or benchmark reruns just the affected cases; a change in an
# engine's code alone does not: delete $(STUDY)/raw/<sweep>/<variant>/ for that. Failed cases are kept
# (status and message in the tables); RETRY_FAILED=1 runs them again.
# Nothing here names a benchmark, an engine or a figure: the sweeps are the files of fiberdem/sweeps/
# (their engines from their [variants.<engine>[-suffix]] tables), the engines the modules of
# fiberdem/engines/, the figures whatever `fiberdem study figures` draws, and the reports one per
# benchmark with a sweep (its notebook studies/<benchmark>.py, else the template studies/_benchmark.py)
# plus the other notebooks of studies/.
.PHONY: study study-docs study-clean FORCE
FORCE:

RESULTS ?= $(or $(FIBERDEM_RESULTS),results)
QUICK ?=
is_quick := $(filter 1 yes true,$(QUICK))
STUDY := $(RESULTS)$(if $(is_quick),/quick)
QFLAG := $(if $(is_quick),--quick)
FD = FIBERDEM_RESULTS=$(abspath $(RESULTS)) $(VENV)/bin/fiberdem
NPROC := $(shell nproc 2>/dev/null || echo 1)
# worker processes per sweep target: JOBS, else all cores, or 1 each under make -jN (recursive: read
# when the recipe runs, where MAKEFLAGS holds -jN)
STUDY_JOBS = $(or $(JOBS),$(if $(filter -j%,$(MAKEFLAGS)),1,$(NPROC)))

SWEEPS := $(basename $(notdir $(wildcard fiberdem/sweeps/*.toml)))
sweep_variants = $(shell sed -n 's/^\[variants\.\([A-Za-z0-9_-]*\)\].*/\1/p' fiberdem/sweeps/$(1).toml)
comma := ,
# a sweep's engines: those of its [variants.<engine>[-suffix]] tables, and every engine unless its
# `engines = [...]` says which
sweep_engine_key = $(shell grep -q '^engines *=' fiberdem/sweeps/$(1).toml && echo yes)
sweep_engine_list = $(subst ",,$(subst $(comma), ,$(shell sed -n 's/^engines *= *\[\(.*\)\].*/\1/p' fiberdem/sweeps/$(1).toml)))
sweep_engines = $(sort $(foreach v,$(call sweep_variants,$(1)),$(firstword $(subst -, ,$(v)))) \
                       $(if $(call sweep_engine_key,$(1)),$(call sweep_engine_list,$(1)),$(STUDY_ENGINES)))
sweep_benchmark = $(shell sed -n 's/^benchmark *= *"\([^"]*\)".*/\1/p' fiberdem/sweeps/$(1).toml)
has_analytic = $(shell grep -q '^\[analytic' fiberdem/sweeps/$(1).toml && echo yes)
# every engine module of fiberdem/engines/ (not _-prefixed, not the contract)
STUDY_ENGINES := $(filter-out base,$(basename $(notdir $(filter-out fiberdem/engines/_%,$(wildcard fiberdem/engines/*.py)))))
README_FIGURE := fig10-string-frequency

ENGINE_STATUS := $(STUDY_ENGINES:%=$(STUDY)/engines/%.status)
RAW_STAMPS := $(foreach s,$(SWEEPS),$(foreach e,$(call sweep_engines,$(s)),$(STUDY)/raw/$(s)/$(e).done))
SWEEP_TABLES := $(SWEEPS:%=$(STUDY)/tables/%.csv)
ANALYTIC_TABLES := $(foreach s,$(SWEEPS),$(if $(call has_analytic,$(s)),$(STUDY)/tables/analytic-$(s).csv))
STUDY_TABLES := $(SWEEP_TABLES) $(ANALYTIC_TABLES) $(STUDY)/tables/agreement.csv $(STUDY)/tables/engines.csv
FIGURES_DRAWN := $(STUDY)/figures/.drawn
BENCHMARK_REPORTS := $(sort $(foreach s,$(SWEEPS),$(subst -,_,$(call sweep_benchmark,$(s)))))
NOTEBOOK_REPORTS := $(filter-out _%,$(basename $(notdir $(wildcard studies/*.py))))
REPORT_NAMES := $(sort $(BENCHMARK_REPORTS) $(NOTEBOOK_REPORTS))
REPORTS := $(REPORT_NAMES:%=$(STUDY)/reports/%.html)
TABLE_SRC := fiberdem/study/tables.py fiberdem/study/sweeps.py fiberdem/study/runner.py
# a case's id follows every parameter as its engine resolves it: when a benchmark changes, the
# runner looks again (and runs only the cases whose id changed)
BENCHMARK_SRC := $(wildcard fiberdem/benchmarks/*.py)

study: setup $(STUDY_TABLES) $(FIGURES_DRAWN) $(REPORTS) $(STUDY)/reports/index.html  ## the cross-validation study: sweeps in every engine, tables, figures, HTML reports (QUICK=1: small subset under results/quick/; JOBS=N workers)
	@echo "study done: $(STUDY)/reports/ ($(notdir $(REPORTS)))"

# which engines are there: runs every time, rewrites a status file only when it changes, so a sweep
# reruns when its engine appears (and says once per run which engines are missing, and why)
$(ENGINE_STATUS) &: FORCE | setup
	@$(FD) study probe --write $(QFLAG)

# one sweep in one engine (all its variants); the runner skips the cases that already have a file
define study_sweep_rules
$(STUDY)/raw/$(1)/$(2).done: fiberdem/sweeps/$(1).toml $(STUDY)/engines/$(2).status $(BENCHMARK_SRC) $(if $(RETRY_FAILED),FORCE)
	$$(FD) study run $(1) --engine $(2) --jobs $$(STUDY_JOBS) $(QFLAG) $(if $(RETRY_FAILED),--retry-failed)
endef
$(foreach s,$(SWEEPS),$(foreach e,$(call sweep_engines,$(s)),$(eval $(call study_sweep_rules,$(s),$(e)))))

define study_table_rules
$(STUDY)/tables/$(1).csv: fiberdem/sweeps/$(1).toml $(filter $(STUDY)/raw/$(1)/%,$(RAW_STAMPS)) $(TABLE_SRC)
	@$$(FD) study tables $(1) $(QFLAG)
$(STUDY)/tables/analytic-$(1).csv: fiberdem/sweeps/$(1).toml $(TABLE_SRC) fiberdem/analytic.py
	@$$(FD) study tables analytic-$(1) $(QFLAG)
endef
$(foreach s,$(SWEEPS),$(eval $(call study_table_rules,$(s))))

$(STUDY)/tables/agreement.csv: $(SWEEP_TABLES) $(TABLE_SRC) $(BENCHMARK_SRC)
	@$(FD) study tables agreement $(QFLAG)

$(STUDY)/tables/engines.csv: $(ENGINE_STATUS) $(TABLE_SRC)
	@$(FD) study tables engines $(QFLAG)

# every figure `fiberdem study figures` knows (the paper's, the summary, one error figure per sweep)
$(FIGURES_DRAWN): $(STUDY_TABLES) fiberdem/study/figures.py fiberdem/study/style.py $(BENCHMARK_SRC)
	@$(FD) study figures $(QFLAG) >/dev/null && touch $@

define study_report_rule
$(STUDY)/reports/$(1).html: $(or $(wildcard studies/$(1).py),studies/_benchmark.py) $(STUDY_TABLES) $(FIGURES_DRAWN) fiberdem/study/claims.py fiberdem/study/reports.py fiberdem/study/present.py
	@$$(FD) study report $(1) $(QFLAG)
endef
$(foreach r,$(REPORT_NAMES),$(eval $(call study_report_rule,$(r))))

# the study on one page: links every report, figure and table present
$(STUDY)/reports/index.html: $(STUDY_TABLES) $(FIGURES_DRAWN) $(REPORTS) fiberdem/study/index.py fiberdem/study/present.py
	@$(FD) study index $(QFLAG)

study-docs: $(RESULTS)/figures/.drawn  ## copy the README's figure from the full study into docs/figures/
	@mkdir -p docs/figures && cp $(RESULTS)/figures/$(README_FIGURE).png docs/figures/ && echo "docs/figures/$(README_FIGURE).png"

study-clean:  ## remove the study's tables, figures, reports and stamps (keeps the case files)
	rm -rf $(STUDY)/tables $(STUDY)/figures $(STUDY)/reports $(STUDY)/engines $(RAW_STAMPS)

clean-results:  ## remove everything generated under results/ (or FIBERDEM_RESULTS: case files, run folders, caches, tables, figures, reports)
	@case "$(abspath $(RESULTS))" in /|"$(abspath .)"|"$(HOME)") echo "clean-results: refusing to remove $(RESULTS)" >&2; exit 2;; esac
	rm -rf -- "$(RESULTS)"

reference-inputs: $(STAMP)  ## regenerate reference_inputs/<engine>/<benchmark>/ (the default cases) for every engine that writes inputs
	$(VENV)/bin/fiberdem reference-inputs

# ==== Speed against accuracy, and stability at the extremes ========================================
# `fiberdem tradeoff` runs the sweeps of fiberdem/sweeps/tradeoff/ (study format, with CPU times; a
# subfolder, so the generic sweeps above do not pick them up); `fiberdem stability` the stable-dt
# bisections, the stability map and the extremes of fiberdem/sweeps/stability/ (one file per
# benchmark). Both go through the study runner: they skip what already has a raw file under
# $(STUDY)/raw/tradeoff/ and $(STUDY)/raw/stability/, and rerun when an engine appears. Nothing here
# names a benchmark: the figures follow the tradeoff sweep files present.
.PHONY: study-tradeoff
TRADEOFF_BENCHMARKS := $(basename $(notdir $(wildcard fiberdem/sweeps/tradeoff/*.toml)))
TRADEOFF_SRC := fiberdem/tradeoff.py $(wildcard fiberdem/sweeps/tradeoff/*.toml) fiberdem/study/runner.py \
                fiberdem/study/sweeps.py
TRADEOFF_TABLES := $(STUDY)/tables/tradeoff.csv $(STUDY)/tables/tradeoff_cheapest.csv
TRADEOFF_FIGURES := $(TRADEOFF_BENCHMARKS:%=$(STUDY)/figures/tradeoff-%.png)
STABILITY_SRC := fiberdem/stability.py $(wildcard fiberdem/sweeps/stability/*.toml) fiberdem/study/runner.py \
                 fiberdem/scene.py $(BENCHMARK_SRC)
STABILITY_OUT := $(STUDY)/tables/stability.csv $(STUDY)/tables/stable_dt.csv \
                 $(STUDY)/tables/stability_map.csv $(STUDY)/figures/stability_map.png
STYLE_SRC := $(wildcard fiberdem/study/style.py)

$(STUDY)/raw/tradeoff.done: $(TRADEOFF_SRC) $(ENGINE_STATUS)
	$(FD) tradeoff run --jobs $(STUDY_JOBS) $(QFLAG)
	@touch $@

$(TRADEOFF_TABLES) $(TRADEOFF_FIGURES) &: $(STUDY)/raw/tradeoff.done fiberdem/tradeoff.py $(STYLE_SRC)
	@$(FD) tradeoff tables $(QFLAG)
	@$(FD) tradeoff figures $(QFLAG)

$(STABILITY_OUT) &: $(STABILITY_SRC) $(ENGINE_STATUS) $(STYLE_SRC)
	$(FD) stability --jobs $(STUDY_JOBS) $(QFLAG)

# the report studies/tradeoff.py (built by the report rules above) also reads these
$(STUDY)/reports/tradeoff.html: $(TRADEOFF_TABLES) $(TRADEOFF_FIGURES) $(STABILITY_OUT)

study-tradeoff: setup $(TRADEOFF_TABLES) $(TRADEOFF_FIGURES) $(STABILITY_OUT)  ## speed/accuracy tables and Pareto figures, stable dt, stability map, extremes alone (QUICK=1)

study: study-tradeoff

# ==== make bench ==================================================================================
# fiberdem/bench.py: the native engine against every external engine, one thread each; prints the
# tables and writes results/bench.csv and results/bench_memory.csv. About 5-10 min on a 2-core
# machine; run it when the machine is quiet (the load average at start and end is in the CSV).
BENCH_ENV := OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1

bench: setup  ## time per step and per case, the native engine against every external engine (results/bench.csv)
	$(BENCH_ENV) $(VENV)/bin/fiberdem bench $(BENCH_ARGS)
