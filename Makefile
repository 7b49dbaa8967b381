# The two commands the README promises: `make demo` and `make test`. Both bootstrap .venv on a
# fresh machine first (Python 3.11 is required: bpy 5.0.1 is built for it only).

PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
CHROMIUM := /usr/bin/chromium
STAMP  := $(VENV)/.installed-dev

.PHONY: demo test lint venv clean-venv

venv: $(STAMP)

$(BIN)/python:
	@command -v $(PYTHON) >/dev/null 2>&1 || { \
	  echo "error: $(PYTHON) not found. horizon-bench needs Python 3.11 (bpy 5.0.1 is built for 3.11 only);"; \
	  echo "       install it (pyenv install 3.11, or apt-get install python3.11 python3.11-venv) or run make PYTHON=/path/to/python3.11"; \
	  exit 1; }
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || { \
	  echo "error: $(PYTHON) is $$($(PYTHON) --version 2>&1), but horizon-bench needs Python 3.11"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade "pip>=24"

# The Blender renderer (bpy, about 800 MB) is part of the install: the tests render small images.
$(STAMP): pyproject.toml setup.py constraints.txt | $(BIN)/python
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dev,blender]'
	@# numba's on-disk caches name the module they were compiled in: drop those of an older install.
	@find core scenes render detector benchmark -name '*.nb[ci]' -delete
	@$(MAKE) --no-print-directory llvm
	@touch $@

# Mitsuba's fast llvm_ad_rgb variant needs LLVM 16 or newer (with 14/15 it aborts): Debian's
# libllvm19, installed when missing; without root or apt-get, say how (Mitsuba then falls back to
# its slower scalar_rgb variant, so this is not an error).
LLVM_OK := $(BIN)/python -c 'import sys; from horizon_bench.render.mitsuba import llvm_version as v, MIN_LLVM as m; \
	sys.exit(not (v() or (0,))[0] >= m)'
.PHONY: llvm
llvm:
	@$(LLVM_OK) 2>/dev/null || { \
	  echo "LLVM 16 or newer is missing (Mitsuba's llvm_ad_rgb variant needs it): installing Debian's libllvm19"; \
	  { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && apt-get update \
	    && DEBIAN_FRONTEND=noninteractive apt-get install -y libllvm19; } || { \
	    echo "warning: could not install libllvm19; Mitsuba will render with its slower scalar_rgb variant."; \
	    echo "         As root on Debian/Ubuntu: apt-get update && apt-get install -y libllvm19"; \
	    echo "         (or set DRJIT_LIBLLVM_PATH to a libLLVM.so of version 16 or newer)"; }; }

# The leaderboard page's test opens it in headless Chromium (tests/benchmark/test_report_html.py).
# Debian's package, installed when missing; without root or apt-get, say how instead.
$(CHROMIUM):
	@echo "Chromium is missing (the HTML report's test needs it): installing Debian's chromium"
	@{ [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && apt-get update \
	   && DEBIAN_FRONTEND=noninteractive apt-get install -y chromium; } || { \
	  echo "error: could not install Chromium ($(CHROMIUM)), which the tests need. As root on Debian/Ubuntu:"; \
	  echo "       apt-get update && apt-get install -y chromium"; \
	  exit 1; }

# The tests start about 250 Python processes (render workers, command lines, cluster workers): with
# PYTHONDONTWRITEBYTECODE set in the environment each of them would compile the project's modules
# from source again, and each pytest worker would rewrite every test module's asserts again.
test: $(STAMP) | $(CHROMIUM)
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	env -u PYTHONDONTWRITEBYTECODE $(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# The main job: render the small default suite, check that each picture shows its horizon at its
# label, run every detector, score, sweep the search's density and the fixed-point word lengths,
# and publish the leaderboard (results/LEADERBOARD.md, leaderboard.csv, .html).
demo: $(STAMP)
	@echo "== 1/6 the demo camera"
	$(BIN)/horizon-bench camera check scenes/presets/cameras/paper-rig.toml --camera cam0
	@echo "== 2/6 render, check the pictures, detect and score (results/suites/demo.toml)"
	$(BIN)/horizon-bench run results/suites/demo.toml
	@echo "== 3/6 sweep the gradient-sampling search (results/sweeps/gradient-sampling.toml)"
	$(BIN)/horizon-bench sweep results/sweeps/gradient-sampling.toml
	@echo "== 4/6 sweep the fixed-point word lengths (results/sweeps/fixed-point.toml)"
	$(BIN)/horizon-bench sweep results/sweeps/fixed-point.toml
	@echo "== 5/6 sweep formats x search sizes: error, latency, LUTs (results/sweeps/hardware.toml; synthesis cached in results/hardware/)"
	$(BIN)/horizon-bench sweep results/sweeps/hardware.toml
	@echo "== 6/6 the leaderboard"
	$(BIN)/horizon-bench leaderboard results/suites/demo.toml

clean-venv:
	rm -rf $(VENV)
