"""A user's camera poses scored against the truth: ``dltlab score --poses`` (pure).

Poses are world to camera in OpenCV's axes (x_cam = R X + t, [right, down, forward]), as
COLMAP's images.txt and the CSV hold them. Per image, as COLMAP's ``model_comparer``
reports: the rotation error, the angle of R_given R_true^T (deg), and the position error,
the distance between the perspective centres C = -R^T t (ground units). With ``align``,
both after the similarity (scale, rotation, translation) that best maps the given centres
onto the true ones in least squares (Umeyama 1991, "Least-squares estimation of
transformation parameters between two point patterns"): for reconstructions in their
own frame and scale. Views the file does not hold are listed as unregistered.
"""


import numpy as np

from ..errors import InputError
from . import stats

COLLINEAR_TOL = 1e-9      # relative second singular value below which the centres lie on a line


def rotation_angle_deg(R):
    """(N,) the rotation angle of each (N, 3, 3) rotation, degrees: atan2 of the axis part's
    length and the trace part, exact to rounding near 0 where arccos((trace - 1) / 2) loses
    half the digits (1e-6 deg for the identity)."""
    R = np.asarray(R, float)
    axis = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    return np.degrees(np.arctan2(np.linalg.norm(axis, axis=-1) / 2.0,
                                 (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0))


def similarity(A, B, path="poses"):
    """(s, R, t) minimising sum |B - (s R A + t)|^2 over points A, B (N, 3) (Umeyama):
    a proper rotation. InputError where the points do not fix it (fewer than 3, or on a line)."""
    A, B = np.asarray(A, float), np.asarray(B, float)
    if len(A) < 3:
        raise InputError(f"{path}: --align needs at least 3 registered images; got {len(A)}")
    ma, mb = A.mean(axis=0), B.mean(axis=0)
    a, b = A - ma, B - mb
    sa = np.linalg.svd(a, compute_uv=False)
    if sa[1] <= COLLINEAR_TOL * max(sa[0], 1e-300):
        raise InputError(f"{path}: --align: the given camera centres lie on a line (or coincide); a similarity "
                         "is not fixed by them")
    U, S, Vt = np.linalg.svd(b.T @ a / len(A))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt)) or 1.0])
    R = U @ D @ Vt
    s = float(np.trace(np.diag(S) @ D) / np.mean(np.sum(a ** 2, axis=1)))
    return s, R, mb - s * R @ ma


def score(truth, poses, path, align=False):
    """(the ``poses`` block, rows for the per-item CSV). ``poses``: ``inputs.Poses``."""
    picked = [(k, truth.view_named(name, f"{path} line {poses.line[k]}")) for k, name in enumerate(poses.image)]
    R_g = np.array([poses.R_world_to_camera[k] for k, _ in picked])
    t_g = np.array([poses.t[k] for k, _ in picked])
    R_t = np.array([v.R for _, v in picked])
    C_g = -np.einsum("nji,nj->ni", R_g, t_g)
    C_t = np.array([v.eop.centre for _, v in picked])
    registered = {v.image for _, v in picked}
    block = {"file": str(path), "images": len(picked),
             "unregistered": [v.image for v in truth.views if v.image not in registered]}

    def errors(R, C):
        rot = rotation_angle_deg(R @ np.swapaxes(R_t, 1, 2))
        pos = np.linalg.norm(C - C_t, axis=1)
        return rot, pos
    rot, pos = errors(R_g, C_g)
    block.update({"rotation_deg": stats.spread(rot), "position": stats.spread(pos)})
    rows = [{"image": v.image, "line": int(poses.line[k]), "rotation_deg": float(rot[n]), "position": float(pos[n])}
            for n, (k, v) in enumerate(picked)]
    if align:
        s, R_a, t_a = similarity(C_g, C_t, path)
        rot_a, pos_a = errors(R_g @ R_a.T, s * C_g @ R_a.T + t_a)
        block["aligned"] = {"scale": s, "rotation_deg_of_alignment": float(rotation_angle_deg(R_a[None])[0]),
                            "translation": t_a.tolist(), "rotation_deg": stats.spread(rot_a),
                            "position": stats.spread(pos_a)}
        for n, r in enumerate(rows):
            r.update({"rotation_deg_aligned": float(rot_a[n]), "position_aligned": float(pos_a[n])})
    return block, rows


def text(block) -> str:
    r, p = block["rotation_deg"], block["position"]
    line = (f"poses: {block['images']} images ({len(block['unregistered'])} of the dataset's not given); rotation "
            f"error median {r['median']:.4g} deg, max {r['max']:.4g}; position error median {p['median']:.4g}, "
            f"max {p['max']:.4g} (ground units)")
    if "aligned" in block:
        a = block["aligned"]
        line += (f"; after the similarity (scale {a['scale']:.6g}) rotation max {a['rotation_deg']['max']:.4g} deg, "
                 f"position max {a['position']['max']:.4g}")
    return line
