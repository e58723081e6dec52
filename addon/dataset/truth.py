"""A view's ground truth (``views/NNNNNN.json``), and its check against itself (``verify``).

Written with the camera Blender rendered (read back: IOP, EOP and lens distortion), in
``vocabulary``'s keys, with OpenCV's K, R, t (and distortion vector) beside them and every
target's true projection and visibility. It holds no timings, paths or checksums, so it
is the same byte for byte whatever the workers, shards or resumes.

A distorted camera adds two keys (an undistorted one has neither, so its file is what it
was before distortion existed):
    "distortion": {"k1", "k2", "p1", "p2", "k3"[, "k4", "k5", "k6"]}   OpenCV's meaning
                  (``dltlab.core.distortion``); k4..k6 only when one is non-zero
    "opencv": {..., "dist": [k1, k2, p1, p2, k3[, k4, k5, k6]]}       cv2's distCoeffs
The true projections are then the distorted ones (``project_to_pixels(..., dist)``); a
target beyond the lens's fold, like one behind the camera, has u = v = null.

A scene with a sensor (``camera.sensor``) adds "sensor" (``sensor.record``: its parameters,
the noise model, how its DN are stored, the generator and the view whose noise it drew),
and --jpeg-quality adds "jpeg_quality"; "image" is the file written, NNNNNN.png or
NNNNNN.jpg. Without them the file is what it was before they existed.

A moving camera (``camera.motion``: ``dltlab.motion``) adds "motion" (its block, the
shutter, the row-time rule), and each target's u, v is then the image the sensor
integrates through the rolling shutter, beside u_global, v_global (the mid-exposure
pose's projection) and t_row (s from mid-exposure, when its row recorded it). The view's
iop, eop, dlt and opencv blocks are the mid-exposure camera, as the exports are.
"""

import numpy as np

from .. import sensor, vocabulary
from ..core.distortion import NAMES as DIST_NAMES
from ..core.distortion import as_distortion
from ..core.dlt import dlt_from_orientation
from ..core.frames import in_frame, opencv_camera, project_to_pixels
from ..motion import Motion, observed

PROJECTION_TOL_PX = 1e-6   # stored projections must agree with the stored camera this well


def distortion_values(dist) -> dict:
    """{k1, k2, p1, p2, k3} of a Distortion, plus k4, k5, k6 when any is non-zero."""
    vec = dist.opencv().tolist()
    return dict(zip(DIST_NAMES, (float(v) for v in vec)))


def image_suffix(jpeg_quality=None):
    """The views' image suffix: ".jpg" with --jpeg-quality (``jpeg_quality`` not None), else ".png"."""
    return ".jpg" if jpeg_quality is not None else ".png"


def view_truth(sc, view, redraws, iop, eop, blender_params, dist=None, jpeg_quality=None):
    """The ground-truth dict of one view (``iop``, ``eop``, ``dist``: read back from
    Blender; ``dist`` None or all zero: an undistorted camera; ``jpeg_quality``: the view's
    image is the JPEG ``NNNNNN.jpg`` of that quality)."""
    dist = None if dist is None or dist.is_zero else dist
    proj = project_to_pixels(sc.points, iop, eop, sc.width_px, sc.height_px, sc.pitch_mm, dist)
    K, R, t = opencv_camera(iop, eop, sc.width_px, sc.height_px, sc.pitch_mm)
    imaged = np.isfinite(proj.uv[:, 0])     # in front (and, with distortion, inside the fold)
    truth = {
        "view": view, "image": f"{view:06d}{image_suffix(jpeg_quality)}", "redraws": redraws,
        "pixel_pitch_mm": sc.pitch_mm,
        "iop": vocabulary.iop_values(iop),
        "eop": vocabulary.eop_values(eop),
        "dlt": dlt_from_orientation(iop, eop).tolist(),
        "opencv": {"K": K.tolist(), "R": R.tolist(), "t": t.tolist(), "width": sc.width_px,
                   "height": sc.height_px, "pixel_centre": "first pixel centre at (0, 0), v down"},
        "blender": blender_params,
        "targets": [{"id": int(i), "X": float(P[0]), "Y": float(P[1]), "Z": float(P[2]),
                     "u": float(proj.uv[k, 0]) if imaged[k] else None,
                     "v": float(proj.uv[k, 1]) if imaged[k] else None, "visible": bool(proj.visible[k])}
                    for k, (i, P) in enumerate(zip(sc.ids, sc.points))],
    }
    if dist is not None:
        truth["distortion"] = distortion_values(dist)
        truth["opencv"]["dist"] = [float(v) for v in dist.opencv()]
    if getattr(sc, "motion", None) is not None:      # as for the sensor: a stand-in may lack the field
        _moving(truth, sc, iop, eop, dist, proj)
    if getattr(sc, "sensor", None) is not None:      # a stand-in for a Scene may lack the field: no sensor
        truth["sensor"] = sensor.record(sc.sensor, view)
    if jpeg_quality is not None:
        truth["jpeg_quality"] = int(jpeg_quality)
    return truth


def motion_record(m: Motion) -> dict:
    """A view's "motion" record (``view_truth``; ``manifest.verify`` compares it with the scene's)."""
    return {"velocity": m.velocity.tolist(), "angular_velocity_deg_s": np.degrees(m.angular_velocity_rad_s).tolist(),
            "exposure_s": m.exposure_s, "readout_s": m.readout_s, "shutter_s": m.shutter_s,
            "rolling_shutter_duration": m.rolling_shutter_duration,
            "row_time": "t_row(j) = ((j + 1) / height - 1/2) readout_s, row j from the top, s from mid-exposure",
            "pose": "eop, opencv and dlt are the mid-exposure pose (t = 0)"}


def _moving(truth, sc, iop, eop, dist, proj):
    """A moving camera's truth (``dltlab.motion``): each target's u, v is the image the
    sensor integrates through the rolling shutter, u_global, v_global the mid-exposure
    pose's projection, t_row the time (s from mid-exposure) its row recorded it; visible
    is judged on u, v."""
    m = Motion.from_block(sc.motion)
    uv, _, t_row = observed(sc.points, iop, eop, m, sc.width_px, sc.height_px, sc.pitch_mm, dist)
    inside = in_frame(uv, sc.width_px, sc.height_px)
    for k, g in enumerate(truth["targets"]):
        seen = bool(np.isfinite(uv[k, 0]))
        g["u_global"], g["v_global"] = g["u"], g["v"]
        g["u"], g["v"] = (float(uv[k, 0]), float(uv[k, 1])) if seen else (None, None)
        g["t_row"] = float(t_row[k]) if seen else None
        g["visible"] = bool(seen and inside[k] and proj.in_front[k])
    truth["motion"] = motion_record(m)


def _check_motion(t, iop, eop, dist, X):
    """Problems of a moving camera's stored truth: u, v and t_row recomputed from its motion."""
    m = Motion.from_block(t["motion"])
    oc = t["opencv"]
    uv, _, t_row = observed(X, iop, eop, m, oc["width"], oc["height"], t["pixel_pitch_mm"], dist)
    stored = np.array([[np.nan if g["u"] is None else g["u"], np.nan if g["v"] is None else g["v"],
                        np.nan if g.get("t_row") is None else g["t_row"]] for g in t["targets"]])
    ok = np.isfinite(uv[:, 0])
    if not np.array_equal(ok, np.isfinite(stored[:, 0])):
        return [f"view {t['view']}: stored rolling-shutter visibility disagrees with the camera's motion"]
    if ok.any():
        d = np.abs(uv[ok] - stored[ok, :2]).max()
        dt = np.abs(t_row[ok] - stored[ok, 2]).max()
        if not (d <= PROJECTION_TOL_PX and dt <= 1e-9):
            return [f"view {t['view']}: stored rolling-shutter truth disagrees with the camera's motion by "
                    f"{d:.3g} px ({dt:.3g} s)"]
    return []


def opencv_project(X, K, R, t, dist_vec=None):
    """Pixels (N, 2) of ground points through OpenCV's camera model, written out in numpy
    (the formula of ``cv2.projectPoints``, OpenCV's calib3d documentation): x = R X + t,
    (x', y') = (x / z, y / z), r^2 = x'^2 + y'^2,
        f   = (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
        x'' = x' f + 2 p1 x' y' + p2 (r^2 + 2 x'^2),  y'' = y' f + p1 (r^2 + 2 y'^2) + 2 p2 x' y'
        u = fx x'' + s y'' + u0,  v = fy y'' + v0.
    ``dist_vec``: 5 or 8 coefficients, or None (none). The skew s = K[0, 1] is applied
    (cv2.projectPoints ignores it: the two agree where s = 0, every COLMAP/OpenCV export).
    NaN for points behind the camera (z <= 0)."""
    x = np.asarray(X, float) @ np.asarray(R, float).T + np.asarray(t, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        xn, yn = x[:, 0] / x[:, 2], x[:, 1] / x[:, 2]
    d = np.zeros(8)
    if dist_vec is not None:
        d[:len(dist_vec)] = dist_vec
    k1, k2, p1, p2, k3, k4, k5, k6 = d
    r2 = xn * xn + yn * yn
    f = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = xn * f + 2 * p1 * xn * yn + p2 * (r2 + 2 * xn * xn)
    yd = yn * f + p1 * (r2 + 2 * yn * yn) + 2 * p2 * xn * yn
    K = np.asarray(K, float)
    uv = np.column_stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]])
    uv[~(x[:, 2] > 0)] = np.nan
    return uv


def check_view(t):
    """Problems (list of lines) of one stored view: its projections against its own camera
    (with its distortion, when it has one), through core's model and through the stored
    OpenCV K, R, t and distortion vector (``opencv_project``)."""
    iop, eop = vocabulary.iop_from_values(t["iop"]), vocabulary.eop_from_values(t["eop"])
    dist = as_distortion(t["distortion"]) if "distortion" in t else None
    oc = t["opencv"]
    X = np.array([[g["X"], g["Y"], g["Z"]] for g in t["targets"]])
    # a moving camera's projections through its mid-exposure pose are u_global, v_global
    u, v = ("u_global", "v_global") if "motion" in t else ("u", "v")
    stored = np.array([[np.nan if g[u] is None else g[u], np.nan if g[v] is None else g[v]]
                       for g in t["targets"]])
    proj = project_to_pixels(X, iop, eop, oc["width"], oc["height"], t["pixel_pitch_mm"], dist)
    uv_cv = opencv_project(X, oc["K"], oc["R"], oc["t"], oc.get("dist"))
    ok = np.isfinite(stored[:, 0])
    bad = []
    if (dist is None) != ("dist" not in oc):
        bad.append(f"view {t['view']}: 'distortion' and opencv 'dist' must be stored together")
    elif not np.array_equal(ok, np.isfinite(proj.uv[:, 0])):
        bad.append(f"view {t['view']}: stored visibility disagrees with the ground truth")
    elif ok.any():
        d1 = np.abs(proj.uv[ok] - stored[ok]).max()
        d2 = np.abs(uv_cv[ok] - stored[ok]).max()
        if not (d1 <= PROJECTION_TOL_PX and d2 <= PROJECTION_TOL_PX):
            bad.append(f"view {t['view']}: stored projections disagree with the ground truth "
                       f"by {max(d1, d2):.3g} px")
    if "motion" in t and not bad:
        bad += _check_motion(t, iop, eop, dist, X)
    return bad
