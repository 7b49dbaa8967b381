# The two commands the README promises: `make demo` and `make test`. Both bootstrap .venv on a
# fresh machine first (Python 3.11 is required: bpy 5.0.1 is built for it only).

PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-dev
DEMO   := demo-out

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
$(STAMP): pyproject.toml constraints.txt | $(BIN)/python
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dev,blender]'
	@touch $@

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

demo: $(STAMP)
	@mkdir -p $(DEMO)
	$(BIN)/horizon-bench camera check scenes/presets/cameras/paper-rig.toml --camera cam0
	$(BIN)/horizon-bench camera check scenes/presets/cameras/gopro-wide.toml
	$(BIN)/horizon-bench horizon --calib scenes/presets/cameras/paper-rig.toml --camera cam0 \
	    --yaw 0 --pitch 3 --roll 12 --mask $(DEMO)/cam0-flat.png
	$(BIN)/horizon-bench horizon --calib scenes/presets/cameras/gopro-wide.toml \
	    --yaw 0 --pitch -8 --roll 25 --earth spherical --altitude 1000 --mask $(DEMO)/gopro-spherical.png
	$(BIN)/horizon-bench scene show paper-plains --out $(DEMO)/paper-plains-flight.png
	$(BIN)/horizon-bench generate paper-plains --labels-only --frames 160 --out $(DEMO)/paper-plains-labels
	@echo "demo: masks, flight plot and labels written to $(DEMO)/"

clean-venv:
	rm -rf $(VENV)
