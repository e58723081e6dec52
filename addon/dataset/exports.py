"""Dataset exports in the formats people load (pure: no bpy).

COLMAP text model (``colmap/cameras.txt``, ``images.txt``, ``points3D.txt``)
    One PINHOLE camera per view (fx, fy, cx, cy). COLMAP puts the centre of the top-left
    pixel at (0.5, 0.5), so its cx = u0 + 0.5 and every 2-D point is u + 0.5, v + 0.5 of
    ours (first pixel centre at 0). Poses are world-to-camera (qw qx qy qz tx ty tz), the
    OpenCV frame [right, down, forward]. A camera with alpha != 0 (skew) has no COLMAP
    model: its view is left out and listed in ``colmap/unrepresentable.txt``, not
    approximated. 2-D points are the true projections of the visible targets; a target's
    POINT3D_ID is its id + 1.
OpenCV FileStorage YAML (``opencv/<view>.yml``)
    camera_matrix (K in px, first pixel centre at 0), distortion_coefficients (zeros),
    R and t (x_cam = R X + t, OpenCV frame), image_width, image_height.
"""

from pathlib import Path

import numpy as np

from ..atomic import write_text, write_with


def quaternion_from_matrix(R):
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, float)
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q if q[0] >= 0 else -q


def write_colmap(views, folder):
    """``views``: ground-truth dicts (``truth.view_truth``) in view order."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cams, imgs, skipped = [], [], []
    tracks = {}
    points = {}
    for v in views:
        oc = v["opencv"]
        if abs(oc["K"][0][1]) > 0:
            skipped.append(f"{v['image']} alpha_rad={v['iop']['alpha_rad']!r}: skew has no COLMAP camera model")
            continue
        img_id = v["view"] + 1
        K = oc["K"]
        cams.append(f"{img_id} PINHOLE {oc['width']} {oc['height']} {K[0][0]!r} {K[1][1]!r} "
                    f"{K[0][2] + 0.5!r} {K[1][2] + 0.5!r}")
        q = quaternion_from_matrix(oc["R"])
        t = oc["t"]
        obs = []
        for tg in v["targets"]:
            if not tg["visible"]:
                continue
            pid = tg["id"] + 1
            tracks.setdefault(pid, []).append((img_id, len(obs)))
            points[pid] = (tg["X"], tg["Y"], tg["Z"])
            obs.append(f"{tg['u'] + 0.5!r} {tg['v'] + 0.5!r} {pid}")
        imgs.append(f"{img_id} {q[0]!r} {q[1]!r} {q[2]!r} {q[3]!r} {t[0]!r} {t[1]!r} {t[2]!r} {img_id} {v['image']}\n"
                    + " ".join(obs))
    write_text(folder / "cameras.txt", "# Camera list: CAMERA_ID, MODEL, WIDTH, HEIGHT, fx, fy, cx, cy\n"
                 + "".join(c + "\n" for c in cams))
    write_text(folder / "images.txt", "# IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
                 "# POINTS2D[] as (X, Y, POINT3D_ID)\n" + "".join(i + "\n" for i in imgs))
    lines = []
    for pid in sorted(points):
        X, Y, Z = points[pid]
        track = " ".join(f"{i} {k}" for i, k in tracks[pid])
        lines.append(f"{pid} {X!r} {Y!r} {Z!r} 255 255 255 0 {track}\n")
    write_text(folder / "points3D.txt", "# POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, "
                 "POINT2D_IDX)\n" + "".join(lines))
    if skipped:
        write_text(folder / "unrepresentable.txt", "".join(s + "\n" for s in skipped))
    return [str(p.relative_to(folder.parent)) for p in sorted(folder.iterdir()) if not p.name.startswith(".")]


def write_opencv_yaml(view, path):
    import cv2

    oc = view["opencv"]

    def write(tmp):
        fs = cv2.FileStorage(str(tmp), cv2.FILE_STORAGE_WRITE)
        fs.write("image_width", int(oc["width"]))
        fs.write("image_height", int(oc["height"]))
        fs.write("camera_matrix", np.array(oc["K"], float))
        fs.write("distortion_coefficients", np.zeros((1, 5)))
        fs.write("R", np.array(oc["R"], float))
        fs.write("t", np.array(oc["t"], float).reshape(3, 1))
        fs.write("pixel_centre_convention", "first pixel centre at (0, 0)")
        fs.release()
    write_with(path, write)
