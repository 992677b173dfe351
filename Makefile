# One setup command, idempotent: `make setup` creates .venv/ and installs everything pinned.
PY      := .venv/bin/python
STAMP   := .venv/.setup-stamp
SRC     := $(shell find spacecraft_sim controller scripts config -type f 2>/dev/null) setup.py setup.cfg package.xml

.PHONY: setup test test-slow main bench clean
setup: $(STAMP)

$(STAMP): requirements.txt constraints.txt $(SRC)
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt -c constraints.txt
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --force-reinstall .
	touch $(STAMP)

# The README's test command (fast suite; slow studies excluded).
test: setup
	$(PY) -m pytest -q -m "not slow" test

# Slow studies and long convergence runs.
test-slow: setup
	$(PY) -m pytest -q -m slow test

# The README's main job.
main: setup
	$(PY) -m spacecraft_sim main

bench: setup
	$(PY) bench/run_all.py

clean:
	rm -rf .venv build *.egg-info

# The paper's studies, full 24 s span (docs/results/: figures, results.md, data/*.npz).
# Clearance-joint runs use the numpy path: expect hours on two cores. Add e.g.
# STUDY_ARGS='--budget 1300' to cap the wall time of every run (runs are then marked truncated).
.PHONY: studies
studies: setup
	$(PY) -m spacecraft_sim study all --out docs/results $(STUDY_ARGS)
