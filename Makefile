# Quick start:  make run   (the full RobEcolo cascade)   |   make test
PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
OUT    ?= results

.PHONY: venv run quick test test-quick bench docs clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,docs]"
	touch $@

venv: $(VENV)/.installed

run: venv
	$(PY) -m robecolo_nlp run --out $(OUT)

quick: venv
	$(PY) -m robecolo_nlp run --quick --out $(OUT)/quick

test: venv
	$(PY) -m pytest

# the quick tier: no solve above 4 mm, no dask cluster, no cascade (tests marked slow or solve)
test-quick: venv
	$(PY) -m pytest -q -m "not slow and not solve"

bench: venv
	$(PY) benchmarks/run_all.py

# the documentation site -> docs/_build/html (runs the tutorial and the README's example;
# every warning is an error)
docs: venv
	$(PY) -m sphinx -W --keep-going -E -b html docs docs/_build/html

clean:
	rm -rf $(VENV) results .pytest_cache
