# thermoplan — the two commands a newcomer runs: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test prepare lint typecheck numba-cache pytest bench openapi clean venv system-deps viewer nodeset durations

# What the tests need; the benchmarks' reference libraries (the `bench` extra: Open3D alone is
# ~300 MB) only for `make bench`.
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev,postgres,dask]"
	touch $(STAMP)

BENCH_STAMP := $(VENV)/.installed-bench

$(BENCH_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e ".[dev,postgres,dask,bench]"
	touch $(BENCH_STAMP)

# The web viewer's script: three.js bundled by esbuild (both from npm, pinned by the lock file)
# into the Python package, so the service needs no CDN at run time.
VIEWER_BUNDLE := service/web/viewer/static/viewer.js
VIEWER_DEPS   := viewer/node_modules/.package-lock.json

$(VIEWER_DEPS): viewer/package.json viewer/package-lock.json
	cd viewer && npm ci --no-audit --no-fund --loglevel=error

$(VIEWER_BUNDLE): $(VIEWER_DEPS) viewer/build.mjs $(wildcard viewer/src/*.js)
	cd viewer && node build.mjs

viewer: $(VIEWER_BUNDLE)

# The OPC Foundation's ISA-95 Job Control NodeSet2 (MIT) that `thermoplan opcua` imports: not in
# the repository; npm's node-opcua-nodesets (pinned by the lock file) ships it unchanged.
NODESET_DEPS := nodeset/node_modules/.package-lock.json

$(NODESET_DEPS): nodeset/package.json nodeset/package-lock.json
	cd nodeset && npm ci --no-audit --no-fund --loglevel=error

nodeset: $(NODESET_DEPS)

venv: $(STAMP) viewer nodeset

demo: $(STAMP) viewer nodeset
	$(VENV)/bin/thermoplan demo --out out/demo

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

typecheck: $(STAMP)
	$(VENV)/bin/mypy api_schemas planning thermal service

# The PostgreSQL store's tests start a throw-away server, the web viewer's tests drive a real
# headless Chromium (both Debian's): install what is missing where we may (root with apt), in one
# apt-get update and one install; else those tests skip with the reason.
SYSTEM_PKGS = $(if $(shell command -v initdb || ls /usr/lib/postgresql/*/bin/initdb 2>/dev/null),,postgresql) \
              $(if $(shell command -v chromium),,chromium)

system-deps:
	@pkgs="$(strip $(SYSTEM_PKGS))"; [ -z "$$pkgs" ] || \
	  { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$pkgs >/dev/null; } || \
	  echo "could not install $$pkgs: the PostgreSQL store / web viewer browser tests will skip"

pytest: $(STAMP) system-deps viewer nodeset
	$(PY) -m pytest -n 2 --timeout=900

# numba's kernels (cache=True) compiled into its on-disk cache once (~50 s of CPU on a fresh
# clone), instead of by each xdist worker at its first use inside a test.
numba-cache: $(STAMP)
	$(PY) -m tests.warm_numba

# CI time: the network-bound steps (apt-get, npm ci) overlap the CPU-bound ones (pip's builds,
# mypy with a cold cache, numba's compiles); pytest then has both cores to itself.
prepare:
	$(MAKE) --no-print-directory -j4 --output-sync=target lint typecheck numba-cache system-deps viewer nodeset

test: prepare
	$(MAKE) --no-print-directory pytest

# The whole suite as CI runs it, recording each module's seconds in tests/durations.json (the
# order the modules run in, longest first; never a result). Run after adding or moving tests.
durations: $(STAMP) system-deps viewer nodeset
	$(PY) -m pytest -n 2 --timeout=900 --store-durations

bench: $(BENCH_STAMP)
	$(PY) -m bench

openapi: $(STAMP)
	$(PY) -m service.web.openapi_export openapi.json

clean:
	rm -rf $(VENV) out build *.egg-info .mypy_cache .ruff_cache .pytest_cache viewer/node_modules nodeset/node_modules $(VIEWER_BUNDLE)
