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

# The main job: generate and compile the active wrist, then evaluate its constraints on one box pair.
demo: $(STAMP)
	$(BIN)/ivdesign gen active_wrist
	$(BIN)/ivdesign eval active_wrist \
	    --design 'R=520:530,r=150:160,alpha=15deg:16deg,beta=15deg:16deg,l=800:810,s=1700:1710' \
	    --pose 'x=-10:10,y=-10:10,z_r=-50:50,phi1=-1deg:1deg,phi2=-1deg:1deg,phi3=-1deg:1deg'

# The test suite (a few minutes).
test: $(STAMP)
	$(BIN)/python -m pytest -q

# Printed figures, not timed tests.
bench: $(STAMP)
	$(BIN)/python benchmarks/bench_evaluator.py

clean:
	rm -rf build results .pytest_cache .hypothesis
