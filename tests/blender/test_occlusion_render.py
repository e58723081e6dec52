"""Markers that hide each other, rendered by Blender: the check uses the ones in front,
excludes the ones behind with their reason, and passes."""

import json
from pathlib import Path

import numpy as np
import pytest

from dltlab import scene_file
from dltlab.check import loop
from dltlab.check.observe import CameraModel
from dltlab.detect.occlusion import overlaps

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.blender
def test_occluded_markers_at_half_resolution(tmp_path):
    """The shipped occluded-markers field (108 markers on a ground grid, three heights, a
    skewed camera) at half the resolution (the same view, markers about 30 px) and 16
    samples: it passes with every declared marker used or explained, none used that a
    nearer one partly hides (from the true camera's footprints), and some hidden."""
    data = json.loads((ROOT / "scenes" / "occluded-markers.json").read_text())
    cam = data["camera"]
    cam.update(width_px=cam["width_px"] // 2, height_px=cam["height_px"] // 2, pixel_pitch_mm=2 * cam["pixel_pitch_mm"])
    data["render"] = {"engine": "CYCLES", "samples": 16, "seed": 0}
    sc = scene_file.validate(data, "occluded-markers, half resolution")
    rep = loop.run_check(None, tmp_path, progress=False, scene_obj=sc)
    assert rep["pass"], rep["failures"]
    assert rep["detection_rms_px"] <= 0.03
    t = rep["targets"]
    unused = {e["id"]: e for e in t["excluded"]}
    assert t["used"] + len(unused) == t["declared"]
    assert all(e["reason"] for e in unused.values())
    assert sum("hidden by marker" in e["reason"] for e in unused.values()) >= 5
    used = {r["id"] for r in rep["residuals"]}
    fp = CameraModel(sc, eop0=sc.eop, iop0=sc.iop).footprints_at(sc.eop)
    behind = [sc.ids[k] for k, over in enumerate(overlaps(fp))
              if any(o.order == "front" and o.covered > 0 for o in over)]
    assert behind and not set(behind) & used
    assert np.isfinite([r["error_over_sigma"] for r in rep["parameters"].values()]).all()
