# latcoop developer commands. `make help` lists them.
PYTHON ?= python3
VENV   ?= .venv
TORCH  ?= torch==2.13.0
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help install demo test test-slow lint bench clean

help: ## List the targets
	@grep -E '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  make %-12s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml setup.py
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q "$(TORCH)"
	$(BIN)/python -m pip install -q -e ".[dev]"
	@touch $(STAMP)

install: $(STAMP) ## Create .venv (if missing) and install latcoop with dev tools; TORCH=... picks the torch build
	@echo "latcoop installed in $(VENV) ($$($(BIN)/python -c 'import torch; print("torch", torch.__version__)'))"

demo: $(STAMP) ## Train and test DiscoNet on the embedded synthetic world (CPU, ~10 min), print the results table
	$(BIN)/latcoop fit experiment=demo

test: $(STAMP) ## Run the default test suite (slow tests excluded)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP) ## Run only the slow tests
	$(BIN)/python -m pytest -q -m slow

lint: $(STAMP) ## Ruff lint of src/ and tests/
	$(BIN)/ruff check src tests

clean: ## Remove run folders and build artefacts (keeps .venv and the scene cache)
	rm -rf runs build dist src/*.egg-info
