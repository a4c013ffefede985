# dropkit — two commands do everything on a fresh machine: `make demo` and `make test`
# (`make docs` builds the documentation site).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STORE  ?= dropkit-store

.PHONY: demo test lint docs install install-test install-docs clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed

$(VENV)/.installed-docs: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $@ $(VENV)/.installed

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test
install-docs: $(VENV)/.installed-docs

# the store is the CLI's default (./dropkit-store), so `dropkit ls` works after `make demo`;
# ingest and simulate are idempotent (a second run reports duplicates), so nothing is deleted
demo: install
	$(BIN)/dropkit ingest --manifest sample_data/campaign.toml --store $(STORE)
	$(BIN)/dropkit ls --store $(STORE)
	$(BIN)/dropkit simulate --store $(STORE) --no-mat --duration 1.3
	$(BIN)/dropkit simulate --store $(STORE) --mat --duration 1.3
	$(BIN)/dropkit il --store $(STORE)
	$(BIN)/dropkit report --store $(STORE) --predicted-reference sim-nomat \
		--predicted-treated sim-mat --criteria templates/criteria.toml \
		--out reports/demo-report.pdf --date 2026-03-20 --status draft

lint: install-test
	$(BIN)/ruff check src tests benchmarks docs

# then the numerical tests once more on another OpenBLAS kernel set (numpy's and scipy's
# OpenBLAS pick theirs by CPU: SkylakeX or Haswell on most machines; Prescott is the plain SSE3
# set, the most different), so a result that holds only on one CPU fails here, not elsewhere
NUMERIC_CORETYPE ?= Prescott

test: install-test lint
	$(BIN)/python -m pytest -n 2 -q
	OPENBLAS_CORETYPE=$(NUMERIC_CORETYPE) $(BIN)/python -m pytest -m numeric -n 2 -q

# the documentation site into build/site (warnings are errors; tests/test_docs.py builds it too)
docs: install-docs
	$(BIN)/mkdocs build --strict

clean:
	rm -rf $(VENV) reports/*.pdf build/site
