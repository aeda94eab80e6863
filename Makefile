# Lucy Live: every target sets up what it needs from nothing (Python 3.11; Python 3.13 is
# found, or built once and cached, by tools/python313.sh).
#   make demo       set up, then the whole emulated studio: calibrate -> bridge -> live -> bake -> video
#   make test       set up, lint, the pure tests on Python 3.11 and 3.13, and the Blender tests
#                   on Blender 5.0, 4.5 LTS and 5.3 (the newest bpy on the registry)
#   make extension  validate the manifest and build the installable zip into dist/
#   make bench      run the benchmarks, results written to docs/

PYTHON ?= python3.11
VENV := .venv
VENV45 := .venv-blender45
VENV53 := .venv-blender53
PY := $(VENV)/bin/python
PY45 := $(VENV45)/bin/python
PY53 := $(VENV53)/bin/python
PYSERIAL_WHEEL := wheels/pyserial-3.5-py2.py3-none-any.whl
OUT ?= out

.PHONY: all setup setup-demo demo test lint pytest pytest-py313 pytest-blender45 pytest-blender53 \
	extension docs-image bench clean

all: test

setup: setup-demo $(VENV45)/.installed $(VENV53)/.installed

# What one Blender (5.0, in .venv) needs: the demo, the extension, the benches.
setup-demo: $(VENV)/.installed $(PYSERIAL_WHEEL)

# The dev venv has the `ndi` extra too, so the NDI loopback test runs (it skips, naming
# the reason, only where the library does not import).
$(VENV)/.installed: pyproject.toml
	@tools/check_system.sh
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade "pip>=24" "setuptools>=68" wheel
	$(PY) -m pip install --quiet -e ".[dev,ndi]"
	touch $@

# Blender 4.5 LTS: the same sources, installed without dependencies over bpy 4.5 (the
# pyproject's other runtime dependencies named here: its `lucy` runs `lucy takes --otio`).
$(VENV45)/.installed: pyproject.toml
	test -x $(PY45) || $(PYTHON) -m venv $(VENV45)
	$(PY45) -m pip install --quiet --upgrade "pip>=24" "setuptools>=68" wheel
	$(PY45) -m pip install --quiet "bpy==4.5.*" "numpy==1.26.4" "pyserial==3.5" \
		"opentimelineio==0.18.1" "pytest==9.2.0" "hypothesis==6.173.2"
	$(PY45) -m pip install --quiet --no-deps -e .
	touch $@

# Blender 5.3 (the newest bpy on the registry): Python 3.13 only, with the numpy Blender 5.1
# and newer are built against (2.3). The interpreter comes from tools/python313.sh (one on
# PATH, else a cached build); the venv is made without ensurepip (a build has none) and
# gets pip from that interpreter's pip.
$(VENV53)/.installed: pyproject.toml | $(VENV)/.installed
	@tools/check_system.sh python3.13
	test -x $(PY53) || { py313=$$(PIP_OF=$(CURDIR)/$(PY) tools/python313.sh) && \
		"$$py313" -m venv --without-pip $(VENV53) && \
		"$$py313" -m pip --python $(PY53) install --quiet "pip>=24"; }
	$(PY53) -m pip install --quiet --upgrade "pip>=24" "setuptools>=68" wheel
	$(PY53) -m pip install --quiet "bpy==5.3.1" "numpy==2.3.5" "pyserial==3.5" \
		"opentimelineio==0.18.1" "pytest==9.2.0" "hypothesis==6.173.2"
	$(PY53) -m pip install --quiet --no-deps -e .
	touch $@

# The extension bundles pyserial so the bridge runs on Blender's own Python.
$(PYSERIAL_WHEEL): | $(VENV)/.installed
	mkdir -p wheels
	$(PY) -m pip download --quiet --no-deps --only-binary=:all: -d wheels "pyserial==3.5"

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

pytest: setup
	$(VENV)/bin/pytest -m "not blender"
	$(VENV)/bin/pytest -m blender

# The pure suite again on Python 3.13 with numpy 2.3 (the 5.3 venv; bpy is not imported).
pytest-py313: setup
	$(VENV53)/bin/pytest -m "not blender"

pytest-blender45: setup
	$(VENV45)/bin/pytest -m blender

pytest-blender53: setup
	$(VENV53)/bin/pytest -m blender

test: lint pytest pytest-py313 pytest-blender45 pytest-blender53

extension: setup-demo
	$(PY) tools/extension.py build --out-dir dist

# The whole emulated studio (tools/demo.sh): the performer first performs the calibration
# sequence through the emulated devices and `lucy calibrate` makes the profile from the
# sensors; then the bridge streams, `lucy live` drives, records and renders Lucy, the take
# is baked and rendered to a video, and a summary is printed.
demo: setup-demo
	VENV=$(VENV) OUT=$(OUT) tools/demo.sh

# The README picture, made by the project's own command.
docs-image: setup-demo
	$(VENV)/bin/lucy build-rig --out $(OUT)/lucy.blend
	$(VENV)/bin/lucy render $(OUT)/lucy.blend --out $(OUT)/docs-image --frames 1:1 \
		--resolution 960x540
	cp $(OUT)/docs-image/lucy_0001.png docs/lucy.png

bench: setup
	@ls bench/*.py >/dev/null 2>&1 || { echo "no benchmarks yet"; exit 0; }
	for b in bench/*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) $(VENV45) $(VENV53) wheels dist build $(OUT) .pytest_cache .ruff_cache
