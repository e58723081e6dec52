"""Where a dataset view is written: one worker process renders its share of the views
(needs bpy). The scene is built once; between views only the camera moves, and with
--vary-iop its interior orientation and distortion are placed again (``camera.place``).
The ground truth holds the camera read back from Blender: IOP, EOP and distortion.

The render: only the regions the targets cover, composited into the whole frame
(``check.regions``: the same pixels as a whole-frame render), where that rule applies
(Cycles: ``regions.whole_frame_reason``) and unless --full-frame; a view one of whose
regions is lit at its edge (a footprint predicted too small: ``regions.touches_edge``) is
rendered again as a whole frame, so a view is never cut.

Per view, each file under a temporary name and renamed (``atomic``): the image
(``NNNNNN.png``, or ``NNNNNN.jpg`` with --jpeg-quality; through the scene's sensor where it
declares one: ``render_view``), the detections (``NNNNNN.det.json``) and last the ground truth
(``NNNNNN.json``), whose presence marks the view complete.
"""

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

from .. import scene_file, sensor
from ..atomic import write_json, write_with
from ..check import regions
from ..check.observe import detect_targets
from ..core import Eop
from ..detect import read_image
from . import intrinsics
from .truth import image_suffix, view_truth

JSON_FORMAT = {"indent": 1, "sort_keys": True}   # every JSON file of a dataset


def view_path(out, view, suffix):
    return Path(out) / "views" / f"{view:06d}{suffix}"


def render_views(cfg, out, jobs, threads, on_done=None, full_frame=False):
    """Render ``jobs`` [(view, EOP values, redraws[, the view's intrinsics or None:
    ``intrinsics.to_job``])] of the dataset ``cfg`` into ``out``,
    calling ``on_done(view)`` after each; ``full_frame``: whole frames, no regions."""
    sc = replace(scene_file.validate(cfg["scene"], "dataset scene"), threads=threads)
    with tempfile.TemporaryDirectory(prefix="dltlab-regions-") as tiles:
        _render_views(sc, out, jobs, on_done, full_frame or regions.whole_frame_reason(sc) is not None, tiles,
                      cfg.get("jpeg_quality"))


def render_view(bscene, cam, vsc, path, tiles, full_frame, view=0, jpeg_quality=None):
    """Render the view's image to ``path``: its regions composited, or the whole frame;
    through the scene's sensor (``vsc.sensor``, its noise drawn for ``view``: ``sensor``),
    and as a JPEG of ``jpeg_quality`` (of the image made 8-bit: ``sensor.to_8bit``) when
    given. Without either, the render's own PNG, as before both existed."""
    from ..blender import camera, render
    from ..blender.build import scene_motion

    post = vsc.sensor is not None or jpeg_quality is not None
    frame = None
    if not full_frame:
        iop, eop, _ = camera.read_camera(cam, bscene, vsc.pitch_mm, vsc.origin)
        plan = regions.plan(regions.swept_boxes(vsc, iop, eop, camera.read_distortion(cam), scene_motion(vsc)))
        frame, _ = render.render_regions(bscene, plan, tiles)
        if regions.touches_edge(frame, plan):
            print(f"[dltlab dataset] {Path(path).name}: {regions.EDGE_REASON}", file=sys.stderr, flush=True)
            frame = None
        elif not post:
            render.write_png(path, frame)
            return
    if not post:
        write_with(path, lambda tmp: render.render_still(bscene, tmp))
        return
    if frame is None:
        frame = _whole_frame(bscene, Path(tiles) / "whole.png")
    if vsc.sensor is not None:
        frame = sensor.apply(frame, vsc.sensor, view)
    if jpeg_quality is None:
        render.write_png(path, frame)     # cv2 writes a uint8 array (an 8-bit sensor) as an 8-bit PNG
    else:
        write_with(path, lambda tmp: _write_jpeg(tmp, sensor.to_8bit(frame), jpeg_quality))


def _whole_frame(bscene, tmp):
    """The whole frame rendered to ``tmp`` and read back (uint16)."""
    import cv2

    from ..blender import render

    try:
        render.render_still(bscene, tmp)
        frame = cv2.imread(str(tmp), cv2.IMREAD_UNCHANGED)
    finally:
        tmp.unlink(missing_ok=True)
    if frame is None:
        raise RuntimeError(f"OpenCV cannot read back the render {tmp}")
    return frame


def _write_jpeg(path, img, quality):
    import cv2

    if not cv2.imwrite(str(path), img, [cv2.IMWRITE_JPEG_QUALITY, int(quality)]):
        raise OSError(f"OpenCV cannot write the JPEG {path}")


def _render_views(sc, out, jobs, on_done, full_frame, tiles, jpeg_quality=None):
    from ..blender import build, camera

    bscene, cam = build.fresh_scene(sc)
    for view, eop_values, redraws, *extra in jobs:
        view_iop = extra[0] if extra else None
        eop = Eop(*eop_values)
        vsc = intrinsics.view_scene(sc, intrinsics.from_job(view_iop))
        if view_iop is not None:     # --vary-iop: the view's own IOP and distortion first
            camera.place(cam, bscene, vsc.iop, eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.origin,
                         sc.camera_model, vsc.dist)
        build.move_camera(cam, eop, sc)
        image = view_path(out, view, image_suffix(jpeg_quality))
        render_view(bscene, cam, vsc, image, tiles, full_frame, view, jpeg_quality)
        iop_b, eop_b, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
        dist_b = camera.read_distortion(cam)
        det, _ = detect_targets(replace(vsc, eop=eop), read_image(image))   # the image as written (a JPEG decoded)
        write_json(view_path(out, view, ".det.json"),
                   {"view": view, "detections": [{"id": int(i), "u": float(u), "v": float(v)}
                                                 for i, (u, v) in zip(det.ids, det.uv)],
                    "missing": det.missing, "duplicated": det.duplicated, "ambiguous": det.ambiguous,
                    "excluded": [{"id": i, "reason": why} for i, why in det.excluded.items()]},
                   **JSON_FORMAT)
        truth = view_truth(sc, view, redraws, iop_b, eop_b, camera.describe(cam, bscene), dist_b, jpeg_quality)
        write_json(view_path(out, view, ".json"), truth, **JSON_FORMAT)    # last: the view is complete
        if on_done is not None:
            on_done(view)
