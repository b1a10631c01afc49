# rcube: `make demo` and `make test` do all set-up on a fresh clone (a .venv with the pinned
# Python dependencies, the rcube wheel built and installed into it).

PYTHON ?= python3
VENV   := .venv
BIN    := $(CURDIR)/$(VENV)/bin
PY     := $(BIN)/python
DEPS   := $(VENV)/.deps-installed
BUILT  := $(VENV)/.rcube-built
RUST_SOURCES := $(shell find crates -name "*.rs" -o -name Cargo.toml) Cargo.toml .cargo/config.toml $(wildcard Cargo.lock) devices/prototype.toml
PY_SOURCES   := $(shell find python -name "*.py")
# The portable wheel (docs/BUILD.md): abi3, manylinux2014 by zig, x86-64 baseline with the batched
# kernels' AVX2 copy chosen at run time. The tests run the wheel itself: it is what make installs.
WHEEL := dist/.rcube-wheel

.PHONY: demo test lint test-rust test-python bench build wheel clean browser

# The main job on the prototype: its summary, the check against MuJoCo, a short haptic session
# on the digital twin (recorded and plotted), and the report with the session in it.
demo: $(BUILT)
	$(BIN)/rcube info
	$(BIN)/rcube verify --states 20000
	mkdir -p out
	$(BIN)/rcube run --scene spring --hand push --duration 5 --record out/session.mcap --overwrite --json
	$(BIN)/rcube replay out/session.mcap
	$(BIN)/rcube report --out out/report --session out/session.mcap
	@echo "report: $(CURDIR)/out/report/report.html"

test: $(BUILT) lint browser test-rust test-python

# The browser tests drive Debian's Chromium headless (playwright's own browser download is never
# used): installed here when missing and make runs as root, else make stops and says how.
browser:
	@if ! command -v chromium >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "make: installing Debian's chromium for the browser tests"; \
	    apt-get install -y -q chromium >/dev/null || { apt-get update -q >/dev/null && apt-get install -y -q chromium >/dev/null; }; \
	  else \
	    echo "make: the browser tests need Chromium: run  sudo apt-get install chromium  and make test again" >&2; exit 1; \
	  fi; \
	fi

# Format and lint: rustfmt (rustfmt.toml), no module cycle in any crate (tools/modgraph.py),
# clippy with warnings as errors, ruff (pyproject.toml).
lint: $(DEPS)
	cargo fmt --all --check
	$(PY) tools/modgraph.py
	cargo clippy --workspace --all-targets -- -D warnings
	$(BIN)/ruff check python tests tools

# On the wheel's build (its target, zig and flags: tools/wheel.py), so that no dependency is
# compiled twice.
test-rust: $(WHEEL)
	$(PY) tools/wheel.py cargo test --workspace --exclude rcube-python --release

# pytest exits 5 when it collects no test: that is not a failure of the suite.
test-python: $(BUILT) browser
	$(PY) -m pytest -q; rc=$$?; if [ $$rc -eq 5 ]; then echo "pytest: no tests collected"; exit 0; fi; exit $$rc

# The model's, the scene rendering's and the velocity estimators' benchmarks, the measured Z-width's
# sweep, the twin's physics figures, then the servo
# loop in real time: first the machine's own floor (an empty loop on the same schedule, and a
# probe of the stalls the machine inflicts on a busy thread), then 10 kHz for 60 s on the twin
# (spring scene, a hand circling) with SCHED_FIFO, without it, and with SCHED_FIFO while a busy
# loop keeps another core busy, each recorded as by default (the file is removed at the end);
# then the network service: state and command latencies on loopback, and the loop with the
# service and three clients against the loop without, in interleaved pairs; last the 3D view:
# its update rate, a headless browser's frame rate, and the loop with and without a viewer; then
# teleoperation: the link's latencies, whole runs, and each stabiliser's largest stable delay.
BENCH_RUN := $(BIN)/rcube run --scene spring --hand circle --rate 10000 --duration 60 --record target/bench-session.mcap --overwrite

bench: $(BUILT) browser
	cargo bench -p rcube-model --bench model -- --warm-up-time 1 --measurement-time 3
	cargo bench -p rcube-runtime --bench render -- --warm-up-time 1 --measurement-time 3
	cargo bench -p rcube-runtime --bench velocity -- --warm-up-time 1 --measurement-time 2
	@echo "== the measured Z-width: the whole map, timed (measured again, not read from the cache)"
	$(BIN)/rcube zwidth --force
	CARGO_TARGET_DIR=$(CURDIR)/target $(BIN)/rcube bench
	cargo bench -p rcube-runtime --bench twin_physics
	cargo bench -p rcube-runtime --bench loop_floor -- --seconds 60
	@echo "== servo loop, 10 kHz, 60 s, SCHED_FIFO requested"
	$(BENCH_RUN)
	@echo "== servo loop, 10 kHz, 60 s, SCHED_OTHER"
	$(BENCH_RUN) --no-fifo
	@echo "== servo loop, 10 kHz, 60 s, SCHED_FIFO requested, another core busy (a busy-loop process)"
	$(PY) -c "while True: pass" & busy=$$!; trap 'kill $$busy' EXIT; $(BENCH_RUN)
	rm -f target/bench-session.mcap
	@echo "== the network service: latencies, and the loop with and without it (interleaved pairs of 20 s runs)"
	$(BIN)/rcube bench-service
	@echo "== the 3D view: the page's updates, the browser's frames, and the loop with and without a viewer (interleaved pairs of 20 s runs)"
	$(BIN)/rcube bench-view
	@echo "== teleoperation: the link's latencies at 1 kHz, whole runs over Zenoh, the largest stable delay per stabiliser"
	$(BIN)/rcube bench-teleop
	@echo "== fuzzing: each input format's target for 30 s (executions and crashes; a crash fails)"
	RCUBE_FUZZ_SECONDS=30 $(PY) tools/wheel.py cargo test --release -p rcube-runtime --test integration fuzz -- --nocapture --test-threads 1
	@echo "== fuzzing the Python side: 5000 random examples per Hypothesis target (a failure fails)"
	RCUBE_HYPOTHESIS_EXAMPLES=5000 $(PY) -m pytest -q -p no:cacheprovider tests/test_fuzz.py --hypothesis-show-statistics

build: $(BUILT)

wheel: $(WHEEL)

$(PY):
	$(PYTHON) -m venv $(VENV)

$(DEPS): requirements.txt | $(PY)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $@

# maturin build --zig --compatibility manylinux2014 (ziglang from PyPI), then auditwheel show:
# fails unless the wheel is manylinux2014 or better.
$(WHEEL): $(DEPS) $(RUST_SOURCES) $(PY_SOURCES) pyproject.toml README.md tools/wheel.py
	$(PY) tools/wheel.py build
	touch $@

# The wheel, installed into .venv (its dependencies are requirements.txt's).
$(BUILT): $(WHEEL)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall dist/rcube-*.whl
	touch $@

clean:
	rm -rf $(VENV) target dist
