# Two commands set everything up on a fresh machine: `make check` and `make test`.
PY      ?= python3.11
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.PHONY: venv check test tables bench plot scenes addon rig clean

venv: $(STAMP)

$(STAMP): requirements.txt requirements-nodeps.txt pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip==25.3 setuptools==80.9.0
	$(BIN)/python -m pip install -q -r requirements.txt
	$(BIN)/python -m pip install -q --no-deps -r requirements-nodeps.txt
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .
	touch $(STAMP)

# The main job: the Blender closed loop on the built-in default scene (the seed's Exp. 1).
check: $(STAMP)
	$(BIN)/dltlab check --out out/check

# The linter first (a few seconds), then the documentation site (mkdocs.yml; --strict turns a
# broken link, a missing anchor or a page left out into a failure), then every test,
# Blender renders included.
test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mkdocs build --strict --site-dir build/site
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/core_throughput.py
	$(BIN)/python benchmarks/accuracy.py
	$(BIN)/python benchmarks/charuco_accuracy.py
	$(BIN)/python benchmarks/detection_suite.py
	$(BIN)/python benchmarks/aruco_crowd.py
	$(BIN)/python benchmarks/render_efficiency.py
	$(BIN)/python benchmarks/occlusion_masks.py
	$(BIN)/python benchmarks/projection_frame.py
	$(BIN)/python benchmarks/score_opencv.py
	$(BIN)/python benchmarks/rig_accuracy.py
	$(BIN)/python benchmarks/degradation.py
	$(BIN)/python benchmarks/calibration_views.py

# The shipped rig: four cameras calibrated from a frame, a wand measured in 3-D (docs/rig.md).
rig: $(STAMP)
	$(BIN)/dltlab rig --rig scenes/rig-4cam.json --out out/rig

tables: $(STAMP)
	$(BIN)/dltlab tables

# The Blender extension zip (dist/), built with Blender's own extension tool.
addon: $(STAMP)
	$(BIN)/python scripts/build_addon.py --out dist

scenes: $(STAMP)
	$(BIN)/python scripts/make_scenes.py

plot: $(STAMP)
	$(BIN)/python scripts/pp_offset_monte_carlo.py --out pp_offset.png

clean:
	rm -rf $(VENV) build dist *.egg-info
