"""A view's ground truth (``views/NNNNNN.json``), and its check against itself (``verify``).

Written with the camera Blender rendered (read back), in ``vocabulary``'s keys, with
OpenCV's K, R, t beside them and every target's true projection and visibility. It holds
no timings, paths or checksums, so it is the same byte for byte whatever the workers,
shards or resumes.
"""

import numpy as np

from .. import vocabulary
from ..core.dlt import dlt_from_orientation
from ..core.frames import opencv_camera, project_to_pixels

PROJECTION_TOL_PX = 1e-6   # stored projections must agree with the stored camera this well


def view_truth(sc, view, redraws, iop, eop, blender_params):
    """The ground-truth dict of one view (``iop``, ``eop``: read back from Blender)."""
    proj = project_to_pixels(sc.points, iop, eop, sc.width_px, sc.height_px, sc.pitch_mm)
    K, R, t = opencv_camera(iop, eop, sc.width_px, sc.height_px, sc.pitch_mm)
    return {
        "view": view, "image": f"{view:06d}.png", "redraws": redraws, "pixel_pitch_mm": sc.pitch_mm,
        "iop": vocabulary.iop_values(iop),
        "eop": vocabulary.eop_values(eop),
        "dlt": dlt_from_orientation(iop, eop).tolist(),
        "opencv": {"K": K.tolist(), "R": R.tolist(), "t": t.tolist(), "width": sc.width_px,
                   "height": sc.height_px, "pixel_centre": "first pixel centre at (0, 0), v down"},
        "blender": blender_params,
        "targets": [{"id": int(i), "X": float(P[0]), "Y": float(P[1]), "Z": float(P[2]),
                     "u": float(proj.uv[k, 0]) if proj.in_front[k] else None,
                     "v": float(proj.uv[k, 1]) if proj.in_front[k] else None, "visible": bool(proj.visible[k])}
                    for k, (i, P) in enumerate(zip(sc.ids, sc.points))],
    }


def check_view(t):
    """Problems (list of lines) of one stored view: its projections against its own camera,
    through core's model and through the stored OpenCV K, R, t."""
    iop, eop = vocabulary.iop_from_values(t["iop"]), vocabulary.eop_from_values(t["eop"])
    oc = t["opencv"]
    X = np.array([[g["X"], g["Y"], g["Z"]] for g in t["targets"]])
    stored = np.array([[np.nan if g["u"] is None else g["u"], np.nan if g["v"] is None else g["v"]]
                       for g in t["targets"]])
    proj = project_to_pixels(X, iop, eop, oc["width"], oc["height"], t["pixel_pitch_mm"])
    h = (X @ np.array(oc["R"]).T + np.array(oc["t"])) @ np.array(oc["K"]).T
    uv_cv = h[:, :2] / h[:, 2:]
    ok = np.isfinite(stored[:, 0])
    bad = []
    if not np.array_equal(ok, proj.in_front):
        bad.append(f"view {t['view']}: stored visibility disagrees with the ground truth")
    elif ok.any():
        d1 = np.abs(proj.uv[ok] - stored[ok]).max()
        d2 = np.abs(uv_cv[ok] - stored[ok]).max()
        if d1 > PROJECTION_TOL_PX or d2 > PROJECTION_TOL_PX:
            bad.append(f"view {t['view']}: stored projections disagree with the ground truth "
                       f"by {max(d1, d2):.3g} px")
    return bad
