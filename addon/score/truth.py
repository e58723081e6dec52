"""A dataset's truth as ``dltlab score`` reads it (pure: no bpy).

``load(folder)`` reads ``dataset.json`` (the generator's settings, the scene file among
them) and every ``views/NNNNNN.json`` (``dataset.truth``): each view's camera as Blender
rendered it (IOP, EOP, distortion; OpenCV's K, R, t) and every target's ground point and
true projection. The truth is checked against itself first (``dataset.truth.check_view``,
what ``dltlab dataset verify`` runs): a score against a truth that does not reproduce its
own projections would grade the user against our mistake.

A dataset's folder is the user's input: every problem with it is one InputError line.
"""

import dataclasses
import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from .. import scene_file, vocabulary
from ..core.distortion import as_distortion
from ..core.params import Eop, Iop
from ..dataset.truth import check_view
from ..errors import InputError


@dataclass
class View:
    """One view's truth."""

    index: int
    image: str                 # the image's file name, as views/NNNNNN.json names it
    iop: Iop
    eop: Eop
    dist: object               # core.distortion.Distortion or None
    K: np.ndarray              # (3, 3) OpenCV's, px
    R: np.ndarray              # (3, 3) world to camera, OpenCV's axes
    t: np.ndarray              # (3,)
    dlt: np.ndarray            # (11,) L1..L11 in the comparator (mm, y up)
    ids: np.ndarray            # (N,) target ids
    X: np.ndarray              # (N, 3) ground points
    uv: np.ndarray             # (N, 2) true projections, px; NaN where not imaged
    visible: np.ndarray        # (N,) in front and inside the frame

    @property
    def camera(self):
        return self.iop, self.eop, self.dist


@dataclass
class Truth:
    folder: Path
    scene: object              # scene_file.Scene
    views: list
    width_px: int
    height_px: int
    pitch_mm: float

    @cached_property
    def by_image(self) -> dict:
        return {v.image: v for v in self.views}

    def view_named(self, name, where) -> "View":
        """The view whose image a user's file names ``name`` (its file name, or a path ending
        in it); InputError starting with ``where`` (the file and line) when none is."""
        view = self.by_image.get(name) or self.by_image.get(Path(name).name)
        if view is None:
            names = sorted(self.by_image)
            raise InputError(f"{where}: image {name!r} is not in the dataset (its images: {names[0]} .. "
                             f"{names[-1]})")
        return view

    def view_scene(self, view):
        """The scene with this view's camera intrinsics (a --vary-iop dataset's views differ)."""
        return dataclasses.replace(self.scene, iop=view.iop, dist=view.dist)

    def shared_intrinsics(self):
        """(Iop, Distortion or None) shared by every view; InputError when the views differ
        (a --vary-iop dataset has no one camera to score a calibration against)."""
        first = self.views[0]
        for v in self.views[1:]:
            same = np.allclose(v.iop.as_array(), first.iop.as_array(), rtol=0, atol=1e-12) and \
                (v.dist is None) == (first.dist is None) and \
                (v.dist is None or np.allclose(v.dist.as_array(), first.dist.as_array(), rtol=0, atol=1e-15))
            if not same:
                raise InputError(f"dataset {self.folder}: its views have different intrinsics (view {first.index} "
                                 f"and view {v.index}: made with --vary-iop); a calibration file holds one camera")
        return first.iop, first.dist


def _read_json(path, what):
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: missing; {what}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None


def _view(t, path):
    try:
        bad = check_view(t)
        if bad:
            raise InputError(f"{path}: the truth disagrees with itself ({bad[0]}); 'dltlab dataset verify' it")
        iop, eop = vocabulary.iop_from_values(t["iop"]), vocabulary.eop_from_values(t["eop"])
        dist = as_distortion(t["distortion"]) if "distortion" in t else None
        oc = t["opencv"]
        g = t["targets"]
        uv = np.array([[np.nan if x["u"] is None else x["u"], np.nan if x["v"] is None else x["v"]] for x in g],
                      float).reshape(-1, 2)
        return View(int(t["view"]), str(t["image"]), iop, eop, dist, np.array(oc["K"], float),
                    np.array(oc["R"], float), np.array(oc["t"], float), np.array(t["dlt"], float),
                    np.array([x["id"] for x in g], np.int64), np.array([[x["X"], x["Y"], x["Z"]] for x in g],
                                                                       float).reshape(-1, 3),
                    uv, np.array([bool(x["visible"]) for x in g]))
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{path}: not a dltlab view's ground truth ({type(exc).__name__}: {exc})") from None


def load(folder) -> Truth:
    """The dataset in ``folder`` (module docstring)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"dataset {folder}: no such folder")
    cfg = _read_json(folder / "dataset.json", "not a dltlab dataset folder (dltlab dataset writes dataset.json)")
    try:
        sc = scene_file.validate(cfg["scene"], f"{folder / 'dataset.json'}: scene")
        n = cfg["views"]
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{folder / 'dataset.json'}: not a dltlab dataset's settings (no scene or views)") from None
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise InputError(f"{folder / 'dataset.json'}: views must be a whole number >= 1; got {n!r}")
    views = []
    for i in range(n):
        path = folder / "views" / f"{i:06d}.json"
        t = _read_json(path, f"the dataset has {n} views; finish it with 'dltlab dataset ... --resume'")
        views.append(_view(t, path))
    seen = {}
    for v in views:
        if v.image in seen:
            raise InputError(f"dataset {folder}: views {seen[v.image]} and {v.index} both name the image {v.image!r}")
        seen[v.image] = v.index
    return Truth(folder, sc, views, sc.width_px, sc.height_px, sc.pitch_mm)
