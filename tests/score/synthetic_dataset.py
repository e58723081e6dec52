"""A dataset folder without Blender, for the score's pure tests: the generator's own
settings, pose planner and truth writer (``dataset.config``, ``dataset.truth``), with the
declared camera standing in for the one Blender reads back (they agree to rounding:
tests/dataset/ checks the real thing). Only what ``dltlab score`` reads is written:
dataset.json and views/NNNNNN.json."""

import json
from pathlib import Path

from dltlab.dataset.config import plan, settings, view_intrinsics
from dltlab.dataset.intrinsics import view_scene
from dltlab.dataset.truth import view_truth


def make(scene_path, out, views=4, seed=0, vary_iop=False, **pose_options):
    sc, cfg = settings(str(scene_path), views, "random", seed, 6, pose_options, vary_iop)
    out = Path(out)
    (out / "views").mkdir(parents=True, exist_ok=True)
    (out / "dataset.json").write_text(json.dumps(cfg, indent=2))
    for v in range(views):
        view_iop = view_intrinsics(sc, cfg, v)
        eop, redraws = plan(sc, cfg, v, view_iop)
        vsc = view_scene(sc, view_iop)
        t = view_truth(vsc, v, redraws, vsc.iop, eop, {}, vsc.dist)
        (out / "views" / f"{v:06d}.json").write_text(json.dumps(t, indent=2))
    return out
