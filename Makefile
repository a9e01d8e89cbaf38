# The two-command contract: `make reproduce` and `make test` (see README).
VENV ?= .venv
PY := $(VENV)/bin/python
PROFILE ?= quick
STAMP := $(VENV)/.installed

.PHONY: test test-fast reproduce bootstrap lint clean-venv grade student-notebooks book

bootstrap: $(STAMP)

# Re-install whenever the pins or the package metadata change. Everything goes into .venv; nothing
# is registered globally (the Jupyter kernel papermill uses is the venv's own bundled python3).
$(STAMP): requirements.txt pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

lint: bootstrap
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/nbstripout --verify notebooks/*.ipynb instructor/*.ipynb

# Two workers: the notebooks in order on one, the other lanes on the other (tests/conftest.py).
# Passive OpenMP waits: two processes' torch threads share two cores, and spinning threads stalled a
# smoke training for minutes instead of 30 s.
TEST_WORKERS ?= 2
test: lint
	OMP_WAIT_POLICY=PASSIVE $(PY) -m pytest -n $(TEST_WORKERS) --dist loadgroup

# The edit loop: the unit lane alone (under 2 minutes), no lint.
test-fast: bootstrap
	$(PY) -m pytest tests/unit

# ONLY="03 04" runs those notebooks alone (a long reproduction in parts; earlier runs are reused).
reproduce: bootstrap
	$(PY) -m safediff_core notebooks --profile $(PROFILE) $(if $(ONLY),--only $(ONLY))

# The course: notebooks/ (the students') is generated from instructor/ (with the answers); edit the
# instructor's copy, then regenerate. `make grade SUBMISSIONS="folder ..."` grades students' copies.
student-notebooks: bootstrap
	$(VENV)/bin/nbstripout instructor/*.ipynb
	$(PY) -m safediff_core student-notebooks

SUBMISSIONS ?= notebooks
grade: bootstrap
	$(PY) -m safediff_core grade $(SUBMISSIONS) --jobs 2 --out grades

# The course site (build/book/index.html): the notebooks make reproduce executed, else each executed
# at smoke here; the committed figures; the syllabus as its front page.
book: bootstrap
	$(PY) -m safediff_core book --out build/book

clean-venv:
	rm -rf $(VENV)
