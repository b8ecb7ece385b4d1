# thermoplan — the two commands a newcomer runs: `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: demo test lint typecheck pytest bench openapi clean venv system-deps viewer

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev,postgres,dask]"
	touch $(STAMP)

# The web viewer's script: three.js bundled by esbuild (both from npm, pinned by the lock file)
# into the Python package, so the service needs no CDN at run time.
VIEWER_BUNDLE := service/viewer/static/viewer.js
VIEWER_DEPS   := viewer/node_modules/.package-lock.json

$(VIEWER_DEPS): viewer/package.json viewer/package-lock.json
	cd viewer && npm ci --no-audit --no-fund --loglevel=error

$(VIEWER_BUNDLE): $(VIEWER_DEPS) viewer/build.mjs $(wildcard viewer/src/*.js)
	cd viewer && node build.mjs

viewer: $(VIEWER_BUNDLE)

venv: $(STAMP) viewer

demo: $(STAMP) viewer
	$(VENV)/bin/thermoplan demo --out out/demo

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

typecheck: $(STAMP)
	$(VENV)/bin/mypy api_schemas planning thermal service

# The PostgreSQL store's tests start a throw-away server: install one where we may (root with
# apt), else those tests skip with the reason.
system-deps:
	@command -v initdb >/dev/null || ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || \
	  { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null; } || \
	  echo "no PostgreSQL server here: the PostgreSQL store tests will skip"
	@# the web viewer's tests drive a real headless Chromium (Debian's package)
	@command -v chromium >/dev/null || \
	  { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } || \
	  echo "no Chromium here: the web viewer's browser tests will skip"

pytest: $(STAMP) system-deps viewer
	$(PY) -m pytest -n 2 --timeout=900

test: lint typecheck pytest

bench: $(STAMP)
	$(PY) -m bench

openapi: $(STAMP)
	$(PY) -m service.openapi_export openapi.json

clean:
	rm -rf $(VENV) out build *.egg-info .mypy_cache .ruff_cache .pytest_cache viewer/node_modules $(VIEWER_BUNDLE)
