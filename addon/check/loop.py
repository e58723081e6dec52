"""The check's stages in order (``check_steps``), and the whole run in a fresh Blender
scene (``run_check``): what ``dltlab check`` and the add-on's Check operator call.

Outputs go to a staging folder inside the output folder and are moved in when complete,
report.json last, so a failed or cancelled run leaves nothing that looks complete.
"""

import os
import shutil
import sys
import tempfile
import time
import traceback
from pathlib import Path

from .. import figures, scene_file, sensor
from ..atomic import write_json, write_text
from ..detect import Detections, read_image
from ..detect.image import as_float
from ..errors import InputError
from ..scene_file import MIN_VISIBLE
from . import analysis, html_report, observe, overlay, regions, report
from .stages import StageFailed, stage

STAGING_PREFIX = ".dltlab-partial-"
# What a run may write besides report.md and report.json: publish removes an earlier run's
# that this run did not write, since beside this report it would read as this run's.
OUTPUTS = ("render.png", "overlay.png", "projection.png", "failure.txt", "report.html")
PLANAR_REFUSAL = (
    "the targets lie on one plane (a single ChArUco board): the 11-parameter DLT needs a 3-D field. A plane fixes "
    "only a homography (8 parameters): with the interior orientation known it gives the camera's pose by a space "
    "resection, which dltlab does not have yet; without it, the principal distance and point cannot be separated "
    "from the pose. Use two or more boards at different angles (or `dltlab dataset`, which renders one board fine)")
MOTION_REFUSAL = (
    "camera.motion: a camera moving through its exposure (and a rolling shutter) has no single pose for the "
    "11-parameter DLT to recover; its images, with their exact per-row truth, are for `dltlab dataset`")
# The messages check_steps yields, one before each stage: the add-on's progress bar counts them.
STAGES = ("reading back Blender's camera", "rendering", "detecting targets",
          "estimating the DLT, decomposing, refining", "writing the overlay and the report")


def _log(progress, msg):
    if progress:
        print(f"[dltlab check] {msg}", file=sys.stderr, flush=True)


def with_render_overrides(sc, engine=None, samples=None, adaptive_threshold=None):
    """``sc`` with the command line's --engine/--samples/--adaptive-threshold, validated again."""
    if not (engine or samples) and adaptive_threshold is None:
        return sc
    over = {"engine": engine, "samples": samples or None, "adaptive_threshold": adaptive_threshold}
    data = dict(sc.raw, render={**sc.raw["render"], **{k: v for k, v in over.items() if v is not None}})
    return scene_file.validate(data, sc.name)


def run_check(scene_path=None, out_dir="out", noise_free=False, progress=True, scene_obj=None,
              engine=None, samples=None, adaptive_threshold=None, projection_depth=None, full_frame=False):
    """Run the whole loop in a fresh Blender scene; returns the report dict
    (``report["pass"]``). Raises InputError for bad input, SetupError for a broken
    environment."""
    from ..blender import build

    t0 = time.perf_counter()
    if scene_obj is None:
        scene_obj = scene_file.load(scene_path) if scene_path else scene_file.validate(
            scene_file.seed_scene_dict("exp1"), "built-in scene seed-exp1")
    sc = with_render_overrides(scene_obj, engine, samples, adaptive_threshold)
    if sc.planar:
        raise InputError(f"{sc.name}: {PLANAR_REFUSAL}")
    if sc.motion:
        raise InputError(f"{sc.name}: {MOTION_REFUSAL}")
    _log(progress, f"scene {sc.name}: {len(sc.points)} {sc.target_kind} targets, "
                   f"{sc.width_px}x{sc.height_px} px, {sc.engine} {report.render_text(report.render_settings(sc))}")
    _log(progress, "building the Blender scene (camera, targets, render settings)")
    bscene, cam = build.fresh_scene(sc)
    return finish(check_steps(sc, bscene, cam, out_dir, noise_free=noise_free, scene_path=scene_path, t0=t0,
                              projection_depth=projection_depth, full_frame=full_frame),
                  progress)


def finish(steps, progress=False):
    """Run a ``check_steps`` generator to its end, logging its messages; returns the report."""
    while True:
        try:
            msg = next(steps)
        except StopIteration as done:
            return done.value
        _log(progress, msg)


def check_steps(sc, bscene, cam, out_dir, noise_free=False, scene_path=None, t0=None, projection_depth=None,
                full_frame=True):
    """The loop on a Blender scene that already holds ``sc``'s camera and targets, as a
    generator: it yields a progress message (starting with one of STAGES) before each
    stage and returns the report (StopIteration.value). Closing it early (Esc in the
    add-on) removes the staging folder, so a cancelled run leaves nothing behind.

    Reading back Blender's camera raises InputError (in the add-on that camera is the
    user's input), the render SetupError for a broken environment. Past them the scene is
    valid, so what the detection, the estimation or the report raises is a failed check
    (``stages``): its report names the stage, and failure.txt keeps the traceback.

    ``full_frame`` False renders only the regions the targets cover (``regions``), after
    a coarse pass over the whole frame; the default renders the whole frame, as the add-on
    does on a user's scene, whose background it does not know."""
    from ..blender import camera, render

    t0 = time.perf_counter() if t0 is None else t0
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out_dir))
    try:
        yield STAGES[0]
        truth_iop, truth_eop, model = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
        truth_dist = camera.read_distortion(cam)
        marks = {"scene": time.perf_counter()}     # when each stage ended (report.timing)
        t_render = 0.0
        path = {"path": "none (noise-free: true projections)"}
        img, pred, a, failed = None, None, None, None
        det = Detections.empty()
        why_whole = None if full_frame else regions.whole_frame_reason(sc)
        if noise_free:
            yield f"{STAGES[1]}: skipped (noise-free: true projections of Blender's camera)"
            yield f"{STAGES[2]}: skipped"
        else:
            yield STAGES[1]
            if full_frame or why_whole:
                t_render = render.render_still(bscene, staging / "render.png")
                path = {"path": "full frame", **({"why": why_whole} if why_whole else {})}
            else:
                try:
                    t_render, path = _render_regions(sc, bscene, staging, truth_iop, truth_eop, truth_dist)
                except StageFailed as exc:     # the composite, not Blender: a failed check
                    failed, path = exc, {"path": "regions (failed)"}
            if sc.sensor is not None and failed is None:
                try:
                    _apply_sensor(sc, staging, path)
                except StageFailed as exc:
                    failed = exc
            yield f"{STAGES[2]} (rendered in {t_render:.2f} s)"
        marks["render"] = time.perf_counter()
        if failed is None:
            try:
                with stage("detection"):
                    if noise_free:
                        det = observe.true_projections(sc, truth_iop, truth_eop, truth_dist)
                    else:
                        # the region path's composite is in memory: the PNG need not be decoded again
                        img = as_float(path["frame"]) if "frame" in path else read_image(staging / "render.png")
                        det, pred = observe.detect_targets(sc, img)
            except StageFailed as exc:
                failed = exc
        marks["detection"] = time.perf_counter()
        yield f"{STAGES[3]} ({len(det.ids)} of {len(sc.ids)} matched)"
        if failed is None and len(det.ids) >= MIN_VISIBLE:
            try:
                with stage("estimation"):
                    a = analysis.analyse(sc, det.ids, det.uv, truth_iop, truth_eop,
                                         correct_eccentricity=not noise_free, truth_dist=truth_dist,
                                         projection_depth=projection_depth)
            except StageFailed as exc:
                failed = exc
        marks["analysis"] = time.perf_counter()
        yield STAGES[4]
        found = (sc, scene_path, model, det, truth_iop, truth_eop, noise_free, img, pred, staging, path)
        if failed is None:
            try:
                with stage("report"):
                    rep, names = _outputs(*found, a)
                    _render_path(rep, path)
                    rep["timing_s"] = report.timing(t0, marks, t_render)
                    md = report.markdown(rep)
                    page = html_report.page(rep, names)
            except StageFailed as exc:
                failed = exc
        if failed is not None:
            rep, names = _failure_outputs(*found, failed)
            _render_path(rep, path)
            rep["timing_s"] = report.timing(t0, marks, t_render)
            md, page = _markdown(rep), _html(rep, names)
        write_text(staging / "report.md", md)
        write_text(staging / "report.html", page)
        write_json(staging / "report.json", rep)
        publish(staging, out_dir, names + ["report.md", "report.html", "report.json"])
        return rep
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _outputs(sc, scene_path, model, det, truth_iop, truth_eop, noise_free, img, pred, staging, path, a):
    """(the report, the files written besides it) of a run that got through its stages;
    ``a`` None: too few targets matched for the DLT, a failed check that shows why."""
    if a is None:
        why = (f"only {len(det.ids)} of {len(sc.ids)} targets matched (the DLT needs {MIN_VISIBLE}): missing "
               f"{len(det.missing)}, ambiguous {len(det.ambiguous)}, duplicated {len(det.duplicated)}, excluded "
               f"{len(det.excluded)}; see overlay.png")
        rep = report.build(sc, scene_path, model, det, None, truth_iop, truth_eop, noise_free, failed_because=why)
    else:
        rep = report.build(sc, scene_path, model, det, a, truth_iop, truth_eop, noise_free)
    names = []
    if a is not None:
        figures.projection_figure(a["projection_map"], staging / "projection.png",
                                  title=f"{sc.name}: the recovered camera over the frame")
        names.append("projection.png")
    if img is None:
        return rep, names
    rep["overlay_factor"] = overlay.overlay(img, sc.ids, det, None if a is None else a["uv_true"],
                                            staging / "overlay.png", pred, gated=sc.target_kind == "disc",
                                            regions=path.get("regions"), escaped=path.get("escaped"))
    return rep, names + ["render.png", "overlay.png"]


def _failure_outputs(sc, scene_path, model, det, truth_iop, truth_eop, noise_free, img, pred, staging, path,
                     failed):
    """(the report, the files written besides it) of a run a stage of which raised: the
    report names the stage, failure.txt keeps the traceback, the render is kept even when
    reading it back is what failed, and the overlay pictures what was found. Each is made
    so that a second failure (a bug in the report or the overlay) still leaves a report."""
    entry = {"stage": failed.stage, "error": type(failed.exc).__name__, "message": str(failed.exc)}
    try:
        rep = report.build(sc, scene_path, model, det, None, truth_iop, truth_eop, noise_free,
                           failed_because=str(failed), failure=entry)
    except Exception:   # noqa: BLE001 - the report of a failure must not fail in turn
        rep = {"scene": sc.name, "scene_file": str(scene_path) if scene_path else None, "pass": False,
               "failures": [str(failed)], "failure": entry, "parameters": {}}
    write_text(staging / "failure.txt", f"dltlab check, scene {sc.name}: {failed}\n\n"
               + "".join(traceback.format_exception(failed)))
    names = ["failure.txt"] + (["render.png"] if (staging / "render.png").exists() else [])
    if img is not None:
        try:
            rep["overlay_factor"] = overlay.overlay(img, sc.ids, det, None, staging / "overlay.png", pred,
                                                    no_estimate=f"{failed.stage} failed",
                                                    gated=sc.target_kind == "disc", regions=path.get("regions"),
                                                    escaped=path.get("escaped"))
            names.append("overlay.png")
        except Exception:   # noqa: BLE001 - the report says what failed; the overlay would only picture it
            pass
    return rep, names


def _render_regions(sc, bscene, staging, iop, eop, dist):
    """The region path (``regions``): the coarse pass, then the regions, composited into
    render.png. Returns (render seconds, the path's record for the report and overlay)."""
    from ..blender import render

    plan = regions.plan(regions.target_boxes(sc, iop, eop, dist))
    coarse, t_coarse = render.render_coarse(bscene, staging, regions.COARSE_PERCENT, regions.COARSE_SAMPLES)
    escaped = regions.escaped(coarse, plan, sc.width_px, sc.height_px)
    with stage("render"):
        frame, t = render.render_regions(bscene, plan, staging)
        if regions.touches_edge(frame, plan):
            # a footprint predicted too small (ours, not the user's): the whole frame instead
            t += render.render_still(bscene, staging / "render.png")
            return t + t_coarse, {"path": "full frame", "why": regions.EDGE_REASON}
        render.write_png(staging / "render.png", frame)
    return t + t_coarse, {"path": "regions", "regions": plan.regions, "frame": frame, "escaped": escaped,
                          "coarse_s": t_coarse, "share": regions.share(plan, sc.width_px, sc.height_px)}


def _apply_sensor(sc, staging, path):
    """The scene's sensor (``sensor``, view 0) on the render, after it and in linear light:
    render.png and the frame detection reads (``path["frame"]``) become the sensor's image
    (an 8-bit PNG for 8 bits). Without a sensor nothing here runs, so render.png is the
    render's own file."""
    import cv2

    from ..blender import render

    with stage("render"):
        frame = path["frame"] if "frame" in path else cv2.imread(str(staging / "render.png"), cv2.IMREAD_UNCHANGED)
        if frame is None:
            raise RuntimeError(f"OpenCV cannot read back {staging / 'render.png'}")
        path["frame"] = sensor.apply(frame, sc.sensor, view=0)
        render.write_png(staging / "render.png", path["frame"])    # cv2 writes a uint8 array as 8 bits


def _render_path(rep, path):
    """The render path into the report: which ran, the regions and their share, the coarse
    pass; a coarse pixel bright outside every region fails the check."""
    r = rep["render_path"] = {k: path[k] for k in ("path", "why") if k in path}
    if path["path"] != "regions":
        return
    plan, esc = path["regions"], path["escaped"]
    r["regions"] = {"count": len(plan), "boxes_px": [[int(v) for v in b] for b in plan],
                    "share": path.get("share")}
    r["coarse_pass"] = {"percent": regions.COARSE_PERCENT, "samples": regions.COARSE_SAMPLES,
                        "seconds": path["coarse_s"], "escaped_pixels": int(len(esc))}
    if len(esc):
        u, v = esc[0]
        rep["pass"] = False
        rep.setdefault("failures", []).append(
            f"the coarse pass found {len(esc)} bright pixel(s) outside every rendered region, the first near "
            f"({u:.0f}, {v:.0f}) px: something emits where no target was predicted (a camera or a target placed "
            "wrong?); see overlay.png, or check with --full-frame")


def _markdown(rep):
    """A failure's report.md; its first lines alone where the report module cannot format it."""
    try:
        return report.markdown(rep)
    except Exception:   # noqa: BLE001 - the report of a failure must not fail in turn
        return f"# dltlab check: {rep['scene']}\n\n**FAIL**: {'; '.join(rep['failures'])}\n"


def _html(rep, names):
    """A failure's report.html; a page of its first lines alone where the page module
    cannot format it."""
    try:
        return html_report.page(rep, names)
    except Exception:   # noqa: BLE001 - the report of a failure must not fail in turn
        return html_report.minimal_page(rep)


def publish(staging, out_dir, names):
    """Move finished files from ``staging`` into ``out_dir``, report.json last: its
    presence marks the output folder complete."""
    for n in OUTPUTS:
        if n not in names:
            # an earlier run's, which beside this report would read as this run's
            (Path(out_dir) / n).unlink(missing_ok=True)
    ordered = [n for n in names if n != "report.json"] + [n for n in names if n == "report.json"]
    for n in ordered:
        os.replace(Path(staging) / n, Path(out_dir) / n)
