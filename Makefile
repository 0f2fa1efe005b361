# carene: two commands on a fresh machine with Python 3.11 and make.
#   make demo   the main job on the embedded default campaign
#   make test   the whole test suite
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
COMPILED := $(VENV)/.compiled
DEMO := build/demo
# carene's modules, compiled to bytecode (__pycache__) as pip compiles an installed package's:
# the editable install runs them from the worktree, and where PYTHONDONTWRITEBYTECODE is set
# nothing else compiles them, so every command compiled carene again (0.03-0.05 s of
# `carene fit`, measured alternated on the 2-core machine at load average 1.5-3).
# A module edited since is compiled again here (compileall compares the source's mtime), and
# Python never runs a stale one: it checks that mtime on import.
SOURCES := $(wildcard carene/*.py doe/*.py fits/*.py sim/*.py reports/*.py data/*.py)

.PHONY: demo test bench clean

# carene/__init__.py holds the version the installed metadata repeats (pyproject.toml reads it)
$(STAMP): pyproject.toml carene/__init__.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

$(COMPILED): $(STAMP) $(SOURCES)
	$(BIN)/python -m compileall -q carene doe fits sim reports data
	touch $(COMPILED)

demo: $(COMPILED)
	$(BIN)/carene init $(DEMO) --force
	$(BIN)/carene plan $(DEMO)/campaign.toml --out $(DEMO)/plan.csv --force
	$(BIN)/carene tank $(DEMO)/campaign.toml $(DEMO)/plan.csv --out $(DEMO)/measured.csv --truth $(DEMO)/truth.csv --force
	$(BIN)/carene scale $(DEMO)/campaign.toml $(DEMO)/measured.csv --out $(DEMO)/fullscale.csv --force
	$(BIN)/carene fit $(DEMO)/campaign.toml $(DEMO)/fullscale.csv --order 3 --out $(DEMO)/hull.json --force
	$(BIN)/carene vpp $(DEMO)/boat.toml --hull $(DEMO)/hull.json --tws 4:20:2 --twa 30:180:5 --out $(DEMO)/polar.csv --polar-file $(DEMO)/polar.pol --plot $(DEMO)/polar.png --force
	$(BIN)/carene simulate race $(DEMO)/boat.toml --hull $(DEMO)/hull.json --tws 5 --duration 250 --out $(DEMO)/race.csv --plot $(DEMO)/race.png --force
	$(BIN)/carene report $(DEMO) --out $(DEMO)/report.html --force

# The suite on every core, up to four (pytest-xdist; a file's tests stay in one worker, so
# that its module fixtures are built once): 2 cores take it in about two minutes.
test: $(COMPILED)
	$(BIN)/python -m pytest -q -n auto --maxprocesses 4 --dist loadfile

bench: $(COMPILED)
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	$(MAKE) demo >/dev/null
	$(BIN)/python benchmarks/bench_commands.py --demo $(DEMO)
	$(BIN)/python benchmarks/bench_plan.py
	$(BIN)/python benchmarks/bench_delft.py
	$(BIN)/python benchmarks/bench_fit.py
	$(BIN)/python benchmarks/bench_truth.py
	$(BIN)/python benchmarks/bench_vpp.py
	$(BIN)/python benchmarks/bench_vpp_fitted.py
	$(BIN)/python benchmarks/bench_sim.py

clean:
	rm -rf $(VENV) build *.egg-info
