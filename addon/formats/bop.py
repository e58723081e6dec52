"""BOP's camera file written for a dataset: ``bop/scene_camera.json`` (pure: no bpy).

The camera file of the BOP format (thodan/bop_toolkit, docs/bop_datasets_format.md,
"Camera parameters"): per image id ("0", "1", ... = the view, its image views/NNNNNN.png,
or NNNNNN.jpg with --jpeg-quality: the truth's "image")
cam_K (3x3, row-wise, px), depth_scale (1.0: there are no depth images), cam_R_w2c
(3x3, row-wise) and cam_t_w2c (3) with s [u, v, 1]' = K (R_w2c X + t_w2c), OpenCV's
camera frame and pixel grid (the first pixel's centre at (0, 0)). Units: BOP's
translations are in mm, but a scene's ground unit is whatever its author chose (the
image side is mm, the ground side is not declared), so cam_t_w2c is written in the
scene's ground units, unscaled (multiply by 1000 for a scene in metres).

BOP's cameras have no distortion (its images are undistorted): for a distorted view
cam_K is the camera without it, the file is written anyway, and the views are listed
in ``bop/distorted.txt`` (their coefficients are in the ground truth and in
opencv/NNNNNN.yml).
"""

from pathlib import Path

import numpy as np

from ..atomic import write_json, write_text


def write_bop(views, folder):
    """``bop/scene_camera.json`` (module docstring) of ground-truth dicts in view order, and
    ``bop/distorted.txt`` listing the distorted views. Returns the files written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cams, distorted = {}, []
    for v in views:
        oc = v["opencv"]
        cams[str(v["view"])] = {"cam_K": np.ravel(oc["K"]).tolist(), "depth_scale": 1.0,
                                "cam_R_w2c": np.ravel(oc["R"]).tolist(), "cam_t_w2c": [float(x) for x in oc["t"]]}
        if oc.get("dist"):
            distorted.append(f"{v['image']} dist={oc['dist']!r}: BOP has no distortion; cam_K is the camera "
                             "without it")
    write_json(folder / "scene_camera.json", cams, indent=1)
    if distorted:
        write_text(folder / "distorted.txt", "".join(s + "\n" for s in distorted))
    return [str(p.relative_to(folder.parent)) for p in sorted(folder.iterdir()) if not p.name.startswith(".")]
