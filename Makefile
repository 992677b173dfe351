# One setup command, idempotent: `make setup` creates .venv/, installs everything pinned,
# installs this package into it (the `ros2 run` layout) and compiles the numba kernels.
PY      := .venv/bin/python
STAMP   := .venv/.setup-stamp
# the sources only: generated files (__pycache__/ with the numba kernel cache, *.pyc, bags)
# never make the stamp stale, so a second `make setup` / `make test` does not reinstall
SRC     := $(shell find spacecraft_sim controller scripts config resource -type f \
                -not -path '*/__pycache__/*' -not -name '*.py[cod]' -not -path '*/.numba_cache/*' \
                2>/dev/null) setup.py setup.cfg package.xml
# numba caches compiled code per source file path: the checkout (`make test`, `make main`)
# and the installed copy (`ros2 run`, the .venv/lib/spacecraft_sim launchers) compile once each
WARM_UP := from spacecraft_sim.solver import warm_up; import spacecraft_sim as p; \
           print(f"  {p.__path__[0]}: {warm_up():.1f} s", flush=True)

.PHONY: setup test test-slow main bench clean
setup: $(STAMP)

$(STAMP): requirements.txt constraints.txt $(SRC)
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt -c constraints.txt
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --force-reinstall .
	@echo "compiling the numba kernels (once per source change, ~1-2 min each for the checkout and the installed copy) ..."
	$(PY) -c '$(WARM_UP)'
	cd / && env -u PYTHONPATH $(CURDIR)/$(PY) -c '$(WARM_UP)'
	touch $(STAMP)

# The README's test command (fast suite; slow studies excluded; includes the import-layer
# contracts of setup.cfg, test/test_layers.py).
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

.PHONY: reference studies
# The fine-step reference ensemble of the clearance scenarios (docs/reference/: one JSON per
# case with every member's figures, reference.md). About 25 CPU-minutes.
reference: setup
	$(PY) -m spacecraft_sim reference --out docs/reference

# The paper's studies, full 24 s span (docs/results/: figures, results.md, data/*.npz), in a
# pool of two worker processes. Add e.g. STUDY_ARGS='--budget 1300' to cap the wall time of
# every run (runs are then marked truncated in results.md).
studies: setup
	$(PY) -m spacecraft_sim study all --out docs/results $(STUDY_ARGS)

# An example campaign: the tolerance dispersion (config/campaigns/tolerance.yaml) at a short
# span on the local cluster, then its report (build/campaign-example/report.md).
.PHONY: campaign-example
campaign-example: setup
	$(PY) -m spacecraft_sim campaign config/campaigns/tolerance.yaml --out build/campaign-example \
	    --duration $(or $(CAMPAIGN_DURATION),4)
	$(PY) -m spacecraft_sim campaign-report build/campaign-example
