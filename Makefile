# Two commands on a fresh machine: `make demo` and `make test`. Each builds its own environment.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
BENCH_STAMP := $(VENV)/.installed-bench

.PHONY: demo test test-clients test-service fuzz lint clean bench

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e .
	touch $(STAMP)

$(TEST_STAMP): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e ".[test]"
	touch $(TEST_STAMP) $(STAMP) $(BENCH_STAMP)

$(BENCH_STAMP): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e ".[bench]"
	touch $(BENCH_STAMP) $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/kinescore demo

test: $(TEST_STAMP)
	$(VENV)/bin/ruff check sdk tests bench examples
	$(VENV)/bin/ruff format --check sdk tests bench examples
	$(VENV)/bin/mypy
	$(PY) -m pytest -q -m "not clients and not service"

# `kinescore serve` under abuse (thousands of starts, a stuck reader and a flooding sensor beside good
# sessions, kill -9, SIGTERM with 500 sessions): 20-90 s a test, so not part of `make test`.
test-service: $(TEST_STAMP)
	$(PY) -m pytest -q -s -m service -p no:cacheprovider

# Compiled example clients (the Rust one builds zenoh from crates.io: 10-30 min cold, cached in
# ~/.cache/kinescore/rust-target). Not part of `make test`.
test-clients: $(TEST_STAMP)
	@echo "building and testing the compiled example clients (a cold Rust build takes 10-30 min)"
	$(PY) -m pytest -v -m clients

# The whole fuzz suite (`make test` runs a fast subset): >= 1000 malformed files per format, >= 10,000
# malformed frames; prints the figures docs/security.md quotes (inputs tried, tracebacks, hangs).
FUZZ_REPORT := $(VENV)/fuzz-report.jsonl
fuzz: $(TEST_STAMP)
	rm -f $(FUZZ_REPORT)
	KINESCORE_FUZZ=full KINESCORE_FUZZ_REPORT=$(FUZZ_REPORT) $(PY) -m pytest -q -m fuzz -p no:cacheprovider
	$(PY) -c 'import json, sys; lines = [json.loads(l) for l in open(sys.argv[1])]; print("fuzz:", ", ".join(f"{sum(x[k] for x in lines)} {k}" for k in ("inputs", "tracebacks", "hangs")))' $(FUZZ_REPORT)

# The browser client (examples/web/README.md): the router with the remote-api plugin (a cold build is
# ~25 min, cached in ~/.cache/kinescore/rust-target) and the page (npm ci + esbuild). Not in `make test`.
.PHONY: web
web:
	scripts/build_router.sh
	scripts/build_web.sh

bench: $(BENCH_STAMP)
	$(VENV)/bin/kinescore bench speed --json
	$(VENV)/bin/kinescore bench accuracy --json
	$(VENV)/bin/kinescore bench latency --json

clean:
	rm -rf $(VENV) build dist
