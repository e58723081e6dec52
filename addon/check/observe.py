"""The scene's targets in the render: detections in pixels, matched to their ids.

Discs carry no id: they are matched by prediction from an *approximate* camera, the
declared one perturbed by the scene's ``approximate`` block, never from the truth. ArUco
markers carry their ids.
"""

import numpy as np

from ..core import Eop, estimate_dlt
from ..core.dlt import dlt_project
from ..core.frames import project_to_pixels
from ..detect import Detections, detect_aruco, detect_discs
from ..errors import InputError

BEHIND_CAMERA_PX = -1e6   # a prediction for a target behind the approximate camera: matches nothing


def approximate_eop(sc) -> Eop:
    """The declared EOP perturbed by the scene's stated amount (never the exact truth):
    each angle by +-angle_deg, the centre by ``position`` along a random direction."""
    rng = np.random.default_rng(sc.approx_seed)
    signs = rng.choice([-1.0, 1.0], 3)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    e = sc.eop
    a = np.radians(sc.approx_angle_deg) * signs
    c = e.centre + sc.approx_position * d
    return Eop(*c.tolist(), e.omega_rad + a[0], e.phi_rad + a[1], e.kappa_rad + a[2])


def detect_targets(sc, img) -> Detections:
    """Detections in pixels of the scene's targets in ``img``."""
    if sc.target_kind == "aruco":
        return detect_aruco(img, sc.dictionary, sc.ids)
    proj = project_to_pixels(sc.points, sc.iop, approximate_eop(sc), sc.width_px, sc.height_px, sc.pitch_mm)
    pred = np.where(proj.in_front[:, None], proj.uv, BEHIND_CAMERA_PX)
    index = {pid: k for k, pid in enumerate(sc.ids)}

    def second_pass(det):
        try:
            L = estimate_dlt(sc.points[[index[i] for i in det.ids]], det.uv).L
        except InputError:
            return None
        return dlt_project(L, sc.points)

    return detect_discs(img, sc.ids, pred, refine=second_pass)


def true_projections(sc, iop, eop) -> Detections:
    """Every target at its true projection (the noise-free loop)."""
    proj = project_to_pixels(sc.points, iop, eop, sc.width_px, sc.height_px, sc.pitch_mm)
    return Detections(list(sc.ids), proj.uv)
