# The documentation site: `.venv/bin/mkdocs build --strict` (make test runs it), or
# `.venv/bin/mkdocs serve` while editing docs/. The default theme needs no network.
site_name: dltlab
site_description: The collinearity equations and the 11-parameter DLT, checked end to end through Blender renders
docs_dir: docs
# build/ is git-ignored
site_dir: build/site
theme:
  name: mkdocs
# the command reference (docs/cli.md) is rendered from the parser at build time
hooks:
  - scripts/docs_hooks.py
markdown_extensions:
  - toc:
      permalink: true
# Every kind of broken link is a warning, so that --strict fails on it: a missing page, a
# missing anchor, an absolute link (which breaks off the site root), a page left out of nav.
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Command reference: cli.md
  - Layout: layout.md
  - Conventions: conventions.md
  - Core:
      - The seed's math: core.md
      - Lens distortion: distortion.md
      - Resection and intersection: orientation.md
  - Blender:
      - The check: check.md
      - Detection: detection.md
      - The add-on: addon.md
  - Calibration files: calibration.md
  - Datasets: dataset.md
  - Scoring your own pipeline: score.md
  - Several cameras in 3-D: rig.md
  - Benchmarks:
      - Overview: benchmarks/index.md
      - Core throughput: benchmarks/core.md
      - The check's accuracy and render settings: benchmarks/check.md
      - Detection: benchmarks/detection.md
      - OpenCV's calibration: benchmarks/calibration.md
      - Scoring OpenCV's pipeline: benchmarks/score.md
      - A rig's 3-D accuracy: benchmarks/rig.md
      - Datasets: benchmarks/dataset.md
      - Images as cameras take them: benchmarks/degradation.md
