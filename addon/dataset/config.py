"""A dataset's settings (``dataset.json``), validated, and the plan of each view's pose."""

import math

from .. import scene_file
from ..errors import InputError
from ..scene_file import MIN_VISIBLE
from . import calibration_poses, intrinsics, poses

MAX_ATTEMPTS = 200   # random poses redrawn at most this often before a view is refused
# JPEG's quality scale: OpenCV writes 0 as 1 and 101 as 100 (the same bytes, measured on
# opencv 4.11), so a value outside is refused rather than recorded as what it is not
JPEG_QUALITY = (1, 100)


def parse_shard(spec):
    try:
        i, n = (int(x) for x in spec.split("/"))
    except (ValueError, AttributeError):
        raise InputError(f"--shard must be I/N with integers, 0 <= I < N; got {spec!r}") from None
    if not (n >= 1 and 0 <= i < n):
        raise InputError(f"--shard must be I/N with 0 <= I < N; got {spec!r}")
    return i, n


def settings(scene_path, views, kind, seed, min_visible, pose_options, vary_iop=False, jpeg_quality=None,
             cells=None):
    """(Scene, the settings dict written to dataset.json); InputError naming a bad option.
    ``vary_iop``, ``jpeg_quality`` (the views as JPEGs of that quality, 1..100) and ``cells``
    (the coverage's cells, 'NXxNY', when not the default: ``coverage``) are recorded only
    when set, so the settings of a dataset without them are what they were before the
    options existed (``--resume`` compares them). Calibration poses record their
    ``max_tilt_deg``, the default included."""
    if not (isinstance(views, int) and views > 0):
        raise InputError(f"--views must be a positive integer; got {views}")
    if kind not in poses.KINDS:
        raise InputError(f"--poses must be one of {poses.KINDS}; got {kind!r}")
    if min_visible < MIN_VISIBLE:
        raise InputError(f"--min-visible must be >= {MIN_VISIBLE} (the DLT needs {MIN_VISIBLE} points); "
                         f"got {min_visible}")
    lo, hi = JPEG_QUALITY
    if jpeg_quality is not None and not (isinstance(jpeg_quality, int) and lo <= jpeg_quality <= hi):
        raise InputError(f"--jpeg-quality must be an integer {lo}..{hi}; got {jpeg_quality}")
    for k, v in pose_options.items():
        if v is not None and (not math.isfinite(v) or v < 0):
            raise InputError(f"--{k.replace('_', '-')} must be a finite number >= 0; got {v}")
    if not (isinstance(seed, int) and seed >= 0):
        raise InputError(f"--seed must be an integer >= 0; got {seed}")
    pose_options = dict(pose_options)
    if kind == "calibration" and pose_options.get("max_tilt_deg") is None:
        pose_options["max_tilt_deg"] = calibration_poses.MAX_TILT_DEG
    if pose_options.get("max_tilt_deg") is not None:
        calibration_poses.check_options(pose_options["max_tilt_deg"])
    sc = scene_file.load(scene_path)
    nxy = calibration_poses.parse_cells(cells if cells is not None else calibration_poses.CELLS,
                                        sc.width_px, sc.height_px)
    cfg = {"scene": sc.raw, "views": views, "poses": kind, "seed": seed,
           "min_visible": min_visible, "pose_options": {k: v for k, v in pose_options.items() if v is not None}}
    if vary_iop:
        cfg["vary_iop"] = True
    if jpeg_quality is not None:
        cfg["jpeg_quality"] = jpeg_quality
    if nxy != calibration_poses.CELLS:
        cfg["cells"] = list(nxy)
    return sc, cfg


def cells(cfg):
    """(nx, ny): the dataset's coverage cells (``settings``); InputError where dataset.json
    holds something else."""
    return calibration_poses.parse_cells(cfg.get("cells", calibration_poses.CELLS), what="dataset.json's cells",
                                         text=False)


def view_intrinsics(sc, cfg, view):
    """The view's own (Iop, Distortion or None) with --vary-iop (``intrinsics``), else None
    (the scene's camera)."""
    return intrinsics.view_intrinsics(sc, cfg["seed"], view) if cfg.get("vary_iop") else None


def plan(sc, cfg, view, view_iop=None):
    """(Eop, redraws) for one view: the first pose that sees ``min_visible`` targets, with
    the view's own (Iop, Distortion or None) ``view_iop`` when given (``view_intrinsics``)."""
    vsc = intrinsics.view_scene(sc, view_iop)
    if cfg["poses"] == "calibration":     # planned all at once, for the scene's own camera
        eop = calibration_poses.plan(sc, cfg["views"], cfg["seed"], cells(cfg), cfg["pose_options"]["max_tilt_deg"],
                                     cfg["min_visible"])[view]
        if scene_file.visible(vsc, vsc.iop, eop).sum() >= cfg["min_visible"]:
            return eop, 0
        raise InputError(f"view {view}: its calibration pose sees fewer than {cfg['min_visible']} targets "
                         "through the view's own intrinsics (--vary-iop); lower --min-visible")
    for attempt in range(MAX_ATTEMPTS):
        eop = poses.pose(cfg["poses"], sc, view, cfg["views"], cfg["seed"], attempt, **cfg["pose_options"])
        if scene_file.visible(vsc, vsc.iop, eop).sum() >= cfg["min_visible"]:
            return eop, attempt
        if cfg["poses"] != "random":
            break  # orbit and strip poses do not change with the attempt
    raise InputError(f"view {view}: no {cfg['poses']} pose in {attempt + 1} tries sees "
                     f"{cfg['min_visible']} targets; widen the ranges or lower --min-visible")
