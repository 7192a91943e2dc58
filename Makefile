# Two commands on a fresh machine: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= demo-out

.PHONY: demo test test-fast setup stubs bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip 2>&1 | grep -v '^WARNING: Location' || true
	$(PY) -m pip install -q -e '.[test]' 2>&1 | grep -v '^WARNING: Location' || true
	$(PY) -c "import solutions, autograder, numpy, trimesh, colour, nbclient" 
	$(PY) -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP)

setup: $(STAMP)
	@echo "lightlab is installed in $(VENV): $(VENV)/bin/lightlab --help (or: source $(VENV)/bin/activate)"

## The main job on bundled defaults.
demo: $(STAMP)
	$(VENV)/bin/lightlab demo --out $(OUT)
	@echo "open $(OUT)/grades/class.html; run lightlab as $(VENV)/bin/lightlab (or: source $(VENV)/bin/activate)"

## The whole suite, slow end-to-end tests included (what CI runs).
test: $(STAMP)
	$(PY) -m pytest -W error -q --durations=15

## Everything but the slow end-to-end tests.
test-fast: $(STAMP)
	$(PY) -m pytest -W error -q -m "not slow"

## Regenerate the student stubs in chapters/ from solutions/.
stubs: $(STAMP)
	$(VENV)/bin/lightlab stubs

## Speed and accuracy measurements (not part of the tests).
bench: $(STAMP)
	$(PY) benchmarks/render.py
	$(PY) benchmarks/grade.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .hypothesis
