# The project's vocabulary. Every target installs what it needs into .venv by itself.
# The interpreter .venv is made from (PYTHON=... chooses another): the first Python 3.11
# with venv and pip and a shared libpython (C hosts of the FMUs preload it) of the
# distribution's python3.11 (Debian's and Ubuntu's are built with profile-guided
# optimization and LTO: the experiments run about 1.2 times faster under it than under a
# default pyenv build of 3.11, README "Speed"), python3.11, then python3 on PATH. An
# existing .venv is kept as it is (`make clean-venv` removes it).
ifeq ($(origin PYTHON),undefined)
PYTHON := $(or $(shell for p in /usr/bin/python3.11 python3.11 python3; do \
	$$p -c 'import ensurepip, os, sys, sysconfig as s; sys.exit(sys.version_info[:2] != \
	(3, 11) or not os.path.isfile(os.path.join(s.get_config_var("LIBDIR") or "", \
	s.get_config_var("INSTSONAME") or "")))' >/dev/null 2>&1 && { echo $$p; break; }; \
	done),python3)
endif
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: all demo test build experiments trajectory bench lint clean clean-venv

all: demo

$(STAMP): pyproject.toml orchestrator/_jacobi.c robotics/_kernels.c
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	# Bytecode of the project's packages, as a regular (non-editable) install has it: a
	# Python run with PYTHONDONTWRITEBYTECODE would otherwise compile them at every start
	# (each worker process of --jobs included). A source edited later is compiled again.
	$(PY) -m compileall -q orchestrator robotics fmus scenarios
	touch $(STAMP)

## build: the FMUs (build/fmus/*.fmu) and SSP packages (build/ssp/*.ssp)
build: $(STAMP)
	$(PY) -m fmus.build --out build/fmus
	$(PY) -m scenarios pack --fmus build/fmus --out build/ssp

## demo: the main job: build everything, run the default cooperative scenario, write results and plots
demo: build
	$(PY) -m scenarios demo --out results

## experiments: all 14 runs of section 5.6 with plots and results/summary.csv
experiments: build
	$(PY) -m scenarios all --out results

## trajectory: regenerate the bundled default trajectory table and its plots
trajectory: $(STAMP)
	$(PY) -m robotics.trajectory --out robotics/data/default_trajectory.csv --plots build/trajectory

## test: the whole test suite
test: $(STAMP)
	$(PY) -m pytest

## bench: benchmarks; they print figures, they do not pass or fail
bench: build
	@for b in bench/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

lint: $(STAMP)
	$(PY) -m ruff check .

clean:
	rm -rf build results .pytest_cache

## clean-venv: remove .venv (the next target makes it again, from PYTHON)
clean-venv:
	rm -rf $(VENV)
