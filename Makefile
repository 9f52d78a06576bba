# The two commands of the README. Each works from a fresh clone: it creates .venv and installs the project.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The main job: generate and compile the paper's active wrist, evaluate its constraints on one box pair,
# then find its feasible design boxes on the 28 check segments at the paper's epsilon, contracting the boxes
# (the default --contract outer+inner+auto: 13.6 s solving on 2026-12-25, gen 10 s with an empty module
# cache: docs/performance.md). --force: the demo
# may run again on the same clone, replacing its results/active_wrist-segments.npz (solve refuses to
# replace an existing results file without it).
demo: $(STAMP)
	$(BIN)/ivdesign gen active_wrist
	$(BIN)/ivdesign eval active_wrist \
	    --design 'R=540:550,r=130:135,alpha=10deg:11deg,beta=10deg:11deg,l=600:620,s=1400:1420' \
	    --pose 'x=90:100,y=90:100,z_r=450:500,phi1=-20deg:-19deg,phi2=-20deg:-19deg,phi3=-30deg:-29deg'
	$(BIN)/ivdesign solve active_wrist --poses segments --force

# The test suite on every core (pytest-xdist; the workers share one module cache), with its 15 slowest
# tests listed (to keep it under about 10 minutes: 8 min 18 s on the 2 cores of 2026-12-25, 13 min one
# test at a time).
test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --durations=15

# Figures, not timed tests: every benchmark in one JSON file and one Markdown table in results/bench/
# (about 30 minutes, most of it the pure-Python reference: 14 minutes).
# `bench_evaluator.py`, `bench_solve.py` and `bench_forms.py` also run on their own and print; then the
# designer's loop against the previous code (bench_loop.py, about 25 minutes: the previous code's forms
# table takes most of it), the contractors (bench_contract.py, a few minutes), the suite of mechanisms
# with the default against every fixed combination of contractors (bench_suite.py, about 15 minutes), and
# select's certified criteria on the wrist's valid boxes (bench_select.py, after a 5-minute solve).
bench: $(STAMP)
	$(BIN)/python benchmarks/suite.py --out results/bench
	cat results/bench/suite.md
	$(BIN)/python benchmarks/bench_loop.py --json results/bench/loop.json
	$(BIN)/python benchmarks/bench_contract.py --json results/bench/contract.json
	$(BIN)/python benchmarks/bench_suite.py --json results/bench/suite_mechanisms.json
	$(BIN)/ivdesign solve active_wrist --poses points --require workspace,accuracy -q --force \
	    --out results/bench/valid-points.npz
	$(BIN)/python benchmarks/bench_select.py results/bench/valid-points.npz

clean:
	rm -rf build results .pytest_cache .hypothesis
