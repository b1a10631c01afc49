# rcube: `make demo` and `make test` do all set-up on a fresh clone (a .venv with the pinned
# Python dependencies, the Rust built into the rcube package).

PYTHON ?= python3
VENV   := .venv
BIN    := $(CURDIR)/$(VENV)/bin
PY     := $(BIN)/python
DEPS   := $(VENV)/.deps-installed
BUILT  := $(VENV)/.rcube-built
RUST_SOURCES := $(shell find crates -name "*.rs" -o -name Cargo.toml) Cargo.toml .cargo/config.toml $(wildcard Cargo.lock) devices/prototype.toml

.PHONY: demo test test-rust test-python bench build clean

# The main job on the prototype: its summary, the check against MuJoCo, and the report.
demo: $(BUILT)
	$(BIN)/rcube info
	$(BIN)/rcube verify --states 20000
	$(BIN)/rcube report --out out/report
	@echo "report: $(CURDIR)/out/report/report.html"

test: $(BUILT) test-rust test-python

test-rust:
	cargo test --workspace --exclude rcube-python --release

# pytest exits 5 when it collects no test: that is not a failure of the suite.
test-python: $(BUILT)
	$(PY) -m pytest -q; rc=$$?; if [ $$rc -eq 5 ]; then echo "pytest: no tests collected"; exit 0; fi; exit $$rc

bench: $(BUILT)
	cargo bench -p rcube-model --bench model -- --warm-up-time 1 --measurement-time 3
	$(BIN)/rcube bench

build: $(BUILT)

$(PY):
	$(PYTHON) -m venv $(VENV)

$(DEPS): requirements.txt | $(PY)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $@

$(BUILT): $(DEPS) $(RUST_SOURCES) pyproject.toml
	VIRTUAL_ENV=$(CURDIR)/$(VENV) PATH="$(BIN):$$PATH" $(BIN)/maturin develop --release --quiet
	touch $@

clean:
	rm -rf $(VENV) target
