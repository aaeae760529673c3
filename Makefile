# latcoop developer commands. `make help` lists them.
PYTHON ?= python3
VENV   ?= .venv
TORCH  ?= torch==2.13.0
TORCH_INDEX ?=
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
COMPILED := $(VENV)/.compiled
RUNS   ?= $(or $(LATCOOP_RUNS),runs)
# The default suite runs in this many processes (pytest-xdist; a file's tests stay in one process,
# so its module fixtures are built once). TEST_JOBS=0 runs it in this process, as plain `pytest` does.
TEST_JOBS ?= 2
# `make benchmark` runs this many steps side by side (each at cores / BENCH_JOBS threads): on the CPU a
# second thread speeds one process up by 1.0-1.8x here, less than a second process does (docs/scaling.md,
# docs/results/findings.md).
BENCH_JOBS ?= 2

.DEFAULT_GOAL := help
.PHONY: help install demo tour test test-slow docs lint benchmark benchmark-objects benchmark-quick benchmark-fusers benchmark-coarse benchmark-long benchmark-robustness benchmark-bandwidth benchmark-e2e benchmark-stream benchmark-timing bench-cost world-stats clean

help: ## List the targets
	@grep -E '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  make %-12s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml setup.py
	@# a venv without pip, then today's pip into it through the system's pip (pip >= 22.3: --python), is 6 s
	@# faster than venv's own ensurepip and an upgrade; an older or missing system pip takes that way.
	@test -x $(BIN)/python || $(PYTHON) -m venv --without-pip $(VENV)
	@$(PYTHON) -m pip --python $(BIN)/python install -q --no-compile --upgrade pip 2> /dev/null \
		|| { $(BIN)/python -m ensurepip -q && $(BIN)/python -m pip install -q --upgrade pip; }
	$(BIN)/python -m pip install -q --no-compile "$(TORCH)" $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX))
	$(BIN)/python -m pip install -q --no-compile -e ".[dev]"
	@touch $(STAMP)

# pip byte-compiles one file at a time (40 s of a 63 s install on 2 cores); compileall uses every
# core, on what latcoop imports (not pip's or networkx's files) and on latcoop's own src/. A file it
# cannot compile (a package's test fixture) only loads from source, hence || true. `make demo` skips
# it: the demo is one process, whose imports compile what they use (about 8 s) for less than the
# whole venv takes (about 20 s).
$(COMPILED): $(STAMP)
	@$(BIN)/python -m compileall -q -j 0 -x '/(pip|networkx)/' src "$$($(BIN)/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')" > /dev/null || true
	@touch $(COMPILED)

install: $(COMPILED) ## Create .venv (if missing) and install latcoop with dev tools; TORCH=... pins torch, TORCH_INDEX=<url> picks the wheel index (e.g. a CUDA build)
	@echo "latcoop installed in $(VENV) ($$($(BIN)/python -c 'import torch; print("torch", torch.__version__)'))"

demo: $(STAMP) ## Train DiscoNet briefly and test it at latency 0 and 5 frames; then the zoo's DiscoNet and bev_flow end to end (with and without its compensator) at 5; print the tables (the steps: python -m latcoop.cli.demo --print)
	$(BIN)/python -m latcoop.cli.demo --runs $(RUNS)

tour: $(COMPILED) ## The effect in a minute, no training: the zoo's DiscoNet at tau = 0 and 5 and bev_flow end to end at 5 on 4 test batches, then their table -> runs/tour/
	@rm -rf $(RUNS)/tour
	$(BIN)/latcoop test -m ckpt_path=zoo:disconet channel=fixed channel.tau=0,5 trainer.limit_test_batches=4 logger=none hydra.sweep.dir=$(RUNS)/tour/disconet
	$(BIN)/latcoop test ckpt_path=zoo:bev_flow_e2e channel=fixed channel.tau=5 trainer.limit_test_batches=4 logger=none hydra.run.dir=$(RUNS)/tour/bev_flow_e2e
	$(BIN)/latcoop report $(RUNS)/tour

benchmark: $(COMPILED) ## The paper's comparison on the default world -> docs/results/benchmark/ (38 min from a fresh clone on 2 cores, two steps at a time, 2026-12-24; see docs/results/benchmark/benchmark.md)
	$(BIN)/python -m latcoop.bench.benchmark --preset full --out docs/results/benchmark --jobs $(BENCH_JOBS)

benchmark-quick: $(COMPILED) ## A small version of `make benchmark` for iterating -> runs/benchmark-quick-report/ (12 min at 1 thread beside a second run, 2026-12-18)
	$(BIN)/python -m latcoop.bench.benchmark --preset quick --out $(RUNS)/benchmark-quick-report

benchmark-fusers: $(COMPILED) ## The fuser table at tau = 0, plus DiscoNet distilled from early fusion (reuses `make benchmark`'s runs) -> docs/results/fusers/
	$(BIN)/python -m latcoop.bench.benchmark --preset fusers --out docs/results/fusers

benchmark-coarse: $(COMPILED) ## Single agent and DiscoNet with the earlier encoder (fusion at 1/8, 4 m cells) -> runs/benchmark-coarse-report/
	$(BIN)/python -m latcoop.bench.benchmark --preset coarse --out $(RUNS)/benchmark-coarse-report

benchmark-long: $(COMPILED) ## Single agent and DiscoNet trained 4 epochs instead of 2 -> runs/benchmark-long-report/
	$(BIN)/python -m latcoop.bench.benchmark --preset long --out $(RUNS)/benchmark-long-report

benchmark-robustness: $(COMPILED) ## AP against pose error (std 0-0.6 m / deg) at tau = 0 and 5 for single, DiscoNet, + SyncNet, late, late + Kalman (reuses `make benchmark`'s training) -> docs/results/robustness/
	$(BIN)/python -m latcoop.bench.benchmark --preset robustness --out docs/results/robustness

benchmark-bandwidth: $(COMPILED) ## Latency from message size: DiscoNet per compression / precision (and SyncNet) against link rate, two steps at a time, 41 min on 2 cores (reuses `make benchmark`'s DiscoNet) -> docs/results/bandwidth/
	$(BIN)/python -m latcoop.bench.benchmark --preset bandwidth --out docs/results/bandwidth --jobs 2

benchmark-objects: $(COMPILED) ## Objects moved (bev_flow) two-stage and end to end, each beside its compensator bypassed, the fine-tuned baseline, late + Kalman, random latency, the fresh world (reuses `make benchmark`'s DiscoNet) -> docs/results/objects/
	$(BIN)/python -m latcoop.bench.benchmark --preset objects --out docs/results/objects --jobs $(BENCH_JOBS)

benchmark-e2e: $(COMPILED) ## SyncNet end to end (experiment=syncnet_e2e, the recipe that meets the tau = 5 target) and its fair baseline, swept at tau = 0-10, 35 min on 2 cores (reuses `make benchmark`'s DiscoNet; 2026-12-24, see docs/results/e2e/benchmark.md) -> docs/results/e2e/
	$(BIN)/python -m latcoop.bench.benchmark --preset e2e --out docs/results/e2e

benchmark-stream: $(COMPILED) ## latcoop stream of the benchmark's models under random and bursty latency, one at a time (their ms per ego frame), reusing make benchmark's and benchmark-objects' runs -> docs/results/stream/
	$(BIN)/python -m latcoop.bench.stream --runs $(RUNS)/benchmark --out docs/results/stream

benchmark-timing: $(COMPILED) ## Window tests on the default world with random sensor phases and real delays of 0-500 ms (and synchronised at 0), reusing make benchmark's and benchmark-objects' runs -> docs/results/timing/
	$(BIN)/python -m latcoop.bench.timing --runs $(RUNS)/benchmark --out docs/results/timing

bench-cost: $(COMPILED) ## Parameters and forward time per ego frame (1 thread) of every compensator -> docs/results/benchmark/compensator_cost.txt
	@mkdir -p docs/results/benchmark
	$(BIN)/python -m latcoop.bench.compensator_cost --repeats 5 --threads 1 > docs/results/benchmark/.compensator_cost.tmp
	@mv docs/results/benchmark/.compensator_cost.tmp docs/results/benchmark/compensator_cost.txt && cat docs/results/benchmark/compensator_cost.txt

world-stats: $(COMPILED) ## Who sees what and how far cars move in the default world -> docs/results/world/world_stats.json (docs/world.md)
	$(BIN)/python -m latcoop.bench.world_stats --preset default --split test --json docs/results/world/world_stats.json

test: $(COMPILED) ## Run the default test suite (slow tests excluded) in TEST_JOBS=2 processes
	$(BIN)/python -m pytest -q $(if $(filter-out 0,$(TEST_JOBS)),-n $(TEST_JOBS) --dist loadfile)

test-slow: $(COMPILED) ## Run only the slow tests
	$(BIN)/python -m pytest -q -m slow

docs: $(COMPILED) ## Build the docs site (MkDocs, API reference from the docstrings) into site/ in strict mode: a warning fails it
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

lint: $(COMPILED) ## Ruff lint of src/, tests/ and the research probes and oracles, and the layers' import contracts (import-linter)
	$(BIN)/ruff check src tests research/probes research/oracles
	$(BIN)/lint-imports

clean: ## Remove run folders and build artefacts (keeps .venv and the scene cache)
	rm -rf $(RUNS) build dist src/*.egg-info
