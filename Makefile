# Two entry points: `make run` (the main job) and `make test`; `make docs` builds the site.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test bench lint clean docs

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test,bench,docs]"
	touch $(STAMP)

run: $(STAMP)
	$(PY) -m jaxhump.design.demo --out out

# The tests run on every core (pytest-xdist; the suite is CPU-bound and single-threaded per
# test). The browser test of the design report needs Debian's chromium: installed here when it is
# missing and this is root with apt-get; when that cannot be done the test skips, saying why.
test: $(STAMP)
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "make test: installing chromium (Debian package) for the design report's browser test"; \
	    timeout 900 sh -c 'apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
	      apt-get install -y -qq --no-install-recommends chromium' >/dev/null 2>&1 \
	      || echo "make test: chromium could not be installed; the browser test will be skipped"; \
	  else \
	    echo "make test: chromium is missing and installing it needs root and apt-get;" \
	      "the browser test will be skipped"; \
	  fi; }
	$(PY) -m pytest -q -n auto --dist worksteal

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do $(PY) $$f || exit 1; done

# The documentation site, into site/; strict: a broken link or reference fails the build.
docs: $(STAMP)
	DISABLE_MKDOCS_2_WARNING=true $(PY) -m mkdocs build --strict --site-dir site

clean:
	rm -rf $(VENV) out site

lint: $(STAMP)
	$(VENV)/bin/ruff check .
