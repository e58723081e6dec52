"""A finished dataset's coverage, exports and manifest (``finish``), and its verification
(``verify``). The manifest is written last, when every view is present: its presence
marks the dataset complete."""

import hashlib
import json
import platform
from pathlib import Path

import numpy as np

from .. import __version__
from ..atomic import write_json
from ..formats import bop, colmap, opencv
from . import coverage
from .calibration_poses import parse_cells
from .config import cells
from .truth import check_view, image_suffix
from .worker import JSON_FORMAT, view_path


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def finish(out, cfg):
    """The coverage (into dataset.json, and coverage.png), the exports and the manifest
    (last), once every view is present."""
    import bpy
    import cv2

    out = Path(out)
    # a finish run again (--resume) rewrites dataset.json: the old manifest must not vouch
    # for the folder meanwhile
    (out / "manifest.json").unlink(missing_ok=True)
    views = [json.loads(view_path(out, v, ".json").read_text()) for v in range(cfg["views"])]
    cfg = {**cfg, "coverage": coverage.of_views(views, cells(cfg))}
    from ..scene_file import validate

    coverage.write_figure(views, cells(cfg), out / "coverage.png",
                          f"{cfg['scene']['name']}: {cfg['views']} {cfg['poses']} views, seed {cfg['seed']}",
                          coverage.groups(validate(cfg["scene"], "dataset scene")))
    colmap.write_model(views, out / "colmap")
    bop.write_bop(views, out / "bop")
    (out / "opencv").mkdir(exist_ok=True)
    for v in views:
        opencv.write_opencv_yaml(v, out / "opencv" / f"{v['view']:06d}.yml")
    write_json(out / "dataset.json", cfg, **JSON_FORMAT)     # its coverage, last before the manifest
    files = sorted(p for p in out.rglob("*") if p.is_file() and p.name != "manifest.json"
                   and not p.name.startswith("."))   # hidden: temporaries (``atomic``) and the like
    manifest = {
        "generator": "dltlab dataset", "settings": {k: v for k, v in cfg.items() if k != "scene"},
        "scene_name": cfg["scene"]["name"], "seed": cfg["seed"], "views": cfg["views"],
        "redrawn": sum(v["redraws"] for v in views),
        "versions": {"dltlab": __version__, "bpy": bpy.app.version_string, "opencv": cv2.__version__,
                     "numpy": np.__version__, "python": platform.python_version()},
        "files": {str(p.relative_to(out)): sha256(p) for p in files},
    }
    write_json(out / "manifest.json", manifest, **JSON_FORMAT)
    return manifest


def _check_image(out, manifest, view, t):
    """Problems of the image a view's truth names: it is the view's file, .jpg exactly
    when the dataset was written with --jpeg-quality (of that quality), and the manifest
    holds its checksum (a missing or corrupt file is the checksums' to report)."""
    q = manifest.get("settings", {}).get("jpeg_quality")
    want = view_path(out, view, image_suffix(q)).name
    if t.get("image") != want or t.get("jpeg_quality") != q:
        return [f"view {view}: the truth names the image {t.get('image')!r} (jpeg_quality {t.get('jpeg_quality')}); "
                f"the dataset's settings make it {want!r} (jpeg_quality {q})"]
    if f"views/{want}" not in manifest.get("files", {}):
        return [f"view {view}: its image views/{want} has no checksum in the manifest"]
    return []


def _dataset_scene(out, problems):
    """The dataset's scene (dataset.json), validated; None, with the problem noted, where it
    cannot be read (None alone where there is none: the manifest's checksums say whether
    it should be there)."""
    from ..errors import InputError
    from ..scene_file import validate

    if not (Path(out) / "dataset.json").exists():
        return None
    try:
        return validate(json.loads((Path(out) / "dataset.json").read_text())["scene"], "dataset.json scene")
    except (OSError, json.JSONDecodeError, KeyError, TypeError, InputError) as exc:
        problems.append(f"{out}: dataset.json does not hold a readable scene ({exc})")
        return None


def _check_imaging(scene, view, t):
    """Problems of a view's motion and sensor records against the dataset's own scene
    (dataset.json): the truth is recomputed from the view's records, so they must be the
    scene's."""
    from .. import sensor
    from ..motion import Motion
    from .truth import motion_record

    bad = []
    want = {"motion": motion_record(Motion.from_block(scene.motion)) if scene.motion else None,
            "sensor": sensor.record(scene.sensor, view) if scene.sensor else None}
    for key, w in want.items():
        if t.get(key) != w:
            bad.append(f"view {view}: its {key} record {'is missing' if key not in t else 'differs from'}"
                       f"{'' if key not in t else ' the one'} the dataset's scene gives")
    return bad


def _check_coverage(out, manifest, truths, problems):
    """Problems of dataset.json's coverage against the one the views' truth gives (a
    dataset made before coverage existed has none, and none is asked of it)."""
    try:
        cfg = json.loads((Path(out) / "dataset.json").read_text())
    except (OSError, json.JSONDecodeError):
        return       # the checksums and _dataset_scene report it
    got = cfg.get("coverage")
    if got is None:
        return
    try:
        nxy = parse_cells(got["cells"], what="cells", text=False)
        want = coverage.of_views(truths, nxy)
        setting = cells(cfg)
    except (KeyError, TypeError, ValueError) as exc:
        problems.append(f"{out}: dataset.json's coverage is unreadable ({exc})")
        return
    if nxy != tuple(setting):
        problems.append(f"{out}: dataset.json's coverage has cells {list(nxy)}; its settings give {list(setting)}")
    for k, w in want.items():
        if k != "cells" and got.get(k) != w:
            problems.append(f"{out}: dataset.json's coverage {k} is {got.get(k)}; the views' truth gives {w}")
    if "coverage.png" not in manifest.get("files", {}):
        problems.append(f"{out}: coverage.png has no checksum in the manifest")


def verify(out):
    """Re-check a dataset: checksums, missing views, the stored ground truth against
    the stored projections, and the coverage against the views. Returns (ok, problems)."""
    out = Path(out)
    problems = []
    mpath = out / "manifest.json"
    if not mpath.exists():
        return False, [f"{out}: no manifest.json (the dataset is incomplete or not a dltlab dataset)"]
    try:
        manifest = json.loads(mpath.read_text())
    except json.JSONDecodeError:
        return False, [f"{mpath}: not valid JSON"]
    for rel, digest in manifest["files"].items():
        p = out / rel
        if not p.exists():
            problems.append(f"missing: {rel}")
        elif sha256(p) != digest:
            problems.append(f"corrupt (checksum): {rel}")
    scene = _dataset_scene(out, problems)
    truths = []
    for v in range(manifest["views"]):
        p = view_path(out, v, ".json")
        if not p.exists():
            problems.append(f"missing view {v}")
            continue
        try:
            t = json.loads(p.read_text())
            if "alpha" in t.get("iop", {}):
                problems.append(f"view {v}: ground truth written before the camera keys were renamed "
                                "(iop.alpha is now iop.alpha_rad); regenerate the dataset")
                continue
            problems.extend(check_view(t))
            truths.append(t)
            problems.extend(_check_image(out, manifest, v, t))
            if scene is not None:
                problems.extend(_check_imaging(scene, v, t))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            problems.append(f"view {v}: unreadable ground truth ({exc})")
    if len(truths) == manifest["views"]:
        _check_coverage(out, manifest, truths, problems)
    return not problems, problems
