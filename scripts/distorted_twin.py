"""Render a distorted scene and its undistorted twin (the same camera pose and IOP,
distortion removed) and write them side by side: the picture of the README and of
docs/check.md.

    python scripts/distorted_twin.py [--scene scenes/distorted-field.json]
                                     [--out docs/images/distorted_twin.png]

The distorted render goes through the custom OSL camera (``blender.camera.osl``), the twin
through the camera the scene would get without its distortion block.
"""

import argparse
import copy
import json
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default=str(ROOT / "scenes" / "distorted-field.json"))
    ap.add_argument("--out", default=str(ROOT / "docs" / "images" / "distorted_twin.png"))
    ap.add_argument("--width", type=int, default=800, help="width of each half in the picture (px)")
    a = ap.parse_args(argv)
    from dltlab import scene_file
    from dltlab.atomic import write_with
    from dltlab.blender import build, render

    data = json.loads(Path(a.scene).read_text())
    twin = copy.deepcopy(data)
    twin["camera"].pop("distortion", None)
    halves = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, d in (("distorted", data), ("undistorted twin", twin)):
            sc = scene_file.validate(d, name)
            bscene, _ = build.fresh_scene(sc)
            png = Path(tmp) / f"{len(halves)}.png"
            render.render_still(bscene, png)
            img = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
            h = round(img.shape[0] * a.width / img.shape[1])
            img = cv2.resize(img, (a.width, h), interpolation=cv2.INTER_AREA)
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
            cv2.rectangle(img, (0, 0), (a.width - 1, h - 1), (90, 90, 90), 1)
            cv2.putText(img, name, (12, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.8, (80, 200, 255), 2, cv2.LINE_AA)
            halves.append(img)
    picture = np.hstack([halves[0], np.zeros((halves[0].shape[0], 8, 3), np.uint8), halves[1]])
    ok, buf = cv2.imencode(".png", picture)
    if not ok:
        print("distorted_twin: OpenCV could not encode the PNG", file=sys.stderr)
        return 3
    write_with(Path(a.out), lambda tmp: Path(tmp).write_bytes(buf.tobytes()))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
