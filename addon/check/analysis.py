"""From pixel observations to the recovered camera, compared with the truth.

The DLT is estimated (``normalized``), decomposed by every method, and refined by the
collinearity equations with all 11 parameters free, started from the closed form. A
disc's centroid is its image ellipse's centre, not the image of its centre
(eccentricity, which grows with (radius/distance)^2 and the tilt); for disc targets it
is corrected with the estimated DLT and the declared target geometry, and the DLT is
estimated again (``ECCENTRICITY_PASSES`` times).
"""

import numpy as np

from .. import vocabulary
from ..core import decompose, estimate_dlt, refine
from ..core.analysis import condition_numbers, normal_angles_deg
from ..core.decomposition import METHODS
from ..core.frames import pixel_to_comparator, project_to_pixels
from ..core.targets import eccentricity
from . import report

ECCENTRICITY_PASSES = 2   # the correction moves the DLT by far less than the noise after two


def analyse(sc, ids, uv, truth_iop, truth_eop, correct_eccentricity=True) -> dict:
    """Estimate, decompose and refine from pixel observations ``uv`` (N, 2) of targets
    ``ids``; compare with the truth. Returns the analysis part of the report."""
    index = [sc.ids.index(i) for i in ids]
    X = sc.points[index]
    xy = pixel_to_comparator(uv, sc.width_px, sc.height_px, sc.pitch_mm)
    est = estimate_dlt(X, xy, method="normalized", ids=ids)
    ecc_px = np.zeros((len(ids), 2))
    if sc.target_kind == "disc" and correct_eccentricity:
        normals = sc.target_normals()[index]
        xy_raw = xy
        for _ in range(ECCENTRICITY_PASSES):
            ecc = eccentricity(est.L, X, normals, sc.target_size / 2)
            xy = xy_raw - ecc
            est = estimate_dlt(X, xy, method="normalized", ids=ids)
        ecc_px = ecc / sc.pitch_mm * [1, -1]
        uv = uv - ecc_px
    methods = {m: decompose(est.L, m, XYZ=X) for m in METHODS}
    start = methods["closed_form"]
    ref = refine(X, xy, start.iop(), start.eop())
    rows = report.compare(vocabulary.camera_values(truth_iop, truth_eop), vocabulary.camera_values(sc.iop, sc.eop),
                          vocabulary.camera_values(ref.iop, ref.eop), vocabulary.std_values(ref.std),
                          sc.sigma_factor)
    uv_true = project_to_pixels(X, truth_iop, truth_eop, sc.width_px, sc.height_px, sc.pitch_mm).uv
    res = uv - uv_true
    cn = condition_numbers(est.L)
    return {
        "parameters": rows,
        "methods": {m: {"iop": vocabulary.camera_values(d.iop(), d.eop())} for m, d in methods.items()},
        "dlt": {"L": est.L.tolist(), "method": est.method, "sigma0_px": est.sigma0 / sc.pitch_mm,
                "condition_number": est.condition_number, "warnings": est.warnings},
        "refinement": {"sigma0_px": ref.sigma0 / sc.pitch_mm, "free": list(ref.free)},
        "conditioning": {"normal_angles_deg": {k: float(v) for k, v in normal_angles_deg(est.L).items()},
                         "cond_D": float(cn["cond_D"]), "cond_D_unit_rows": float(cn["cond_D_unit_rows"])},
        "residuals": [{"id": i, "du_px": float(r[0]), "dv_px": float(r[1])} for i, r in zip(ids, res)],
        "detection_rms_px": float(np.sqrt((res ** 2).sum(1).mean())),
        "eccentricity_correction_max_px": float(np.linalg.norm(ecc_px, axis=1).max()),
        "detection_rms_uncorrected_px": float(np.sqrt(((res + ecc_px) ** 2).sum(1).mean())),
        "detection_max_px": float(np.linalg.norm(res, axis=1).max()),
        "uv_true": uv_true,
    }
