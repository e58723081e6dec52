"""Detection against the exact truth on images as a real camera takes them: sensor noise,
defocus, motion blur, JPEG, printed targets under light; and a rolling-shutter dataset.

Three fields, one per kind of target, each 2 m in front of a 1280 x 960 camera of 8 mm
principal distance and 5 um pixels (1600 px focal length), depths 1.8-2.2 m (``fields``):
30 discs of 20 mm, 20 ArUco markers of 40 mm (DICT_4X4_50), and two ChArUco boards of 7 x 5
squares of 40 mm at 30 degrees to each other. Every figure is a dataset view's own
(``dataset.worker.render_view``, the view truth of ``dataset.truth.view_truth``, the
detections of ``check.observe.detect_targets``, as ``dltlab dataset`` writes them): the
detections against the truth's u, v in px: their count, RMS and mean (the bias).

Settings (each alone, on the ideal emissive render):
* sensor noise: full well 2,000 / 10,000 / 50,000 e-, read noise 2 and 20 e-, 12 bits;
* defocus: the blur circle at the fields' 2 m 1, 2 and 4 px across (``camera.aperture``,
  the f-number solved from ``lens.blur_diameter_px``, focus at 1 m);
* motion blur: a sideways camera smearing the image by 1, 2.5 and 5 px over a 10 ms global
  shutter (``camera.motion``, readout 0);
* JPEG quality 50, 75, 90, 100 (``--jpeg-quality``);
* printed targets under the default sun (``targets.material``), against emissive.

It writes the table into docs/benchmarks/degradation.md and the plot
docs/images/degradation.png. Then a rolling-shutter dataset (``dltlab dataset``, 6 views of
the disc field, rows read over 20 ms, each exposed 2 ms, 0.5 m/s sideways at 2 m, a 12-bit
sensor of 10,000 e- and 5 e- read noise): its detections against the rolling-shutter truth
and against the mid-exposure projection (u_global, v_global). The last lines:
    rs_global_rms_px=G
    rs_truth_rms_px=R        (the goal: R <= 0.05)

    python benchmarks/degradation.py [--quick] [--plot PATH]

About 10 minutes on 2 cores (--quick: the disc field alone, fewer settings).
"""

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PLOT = ROOT / "docs" / "images" / "degradation.png"
KINDS = ("disc", "aruco", "charuco")
DISTANCE_M = 2.0
FOCAL_MM, PITCH_MM, W, H = 8.0, 0.005, 1280, 960
RS = {"views": 6, "readout_s": 0.02, "exposure_s": 0.002, "speed_m_s": 0.5,
      "sensor": {"full_well_e": 10000, "read_noise_e": 5, "bit_depth": 12, "seed": 0}}


def camera():
    """The camera 2 m above the fields' centre, looking down (ground X right, Y up in the image)."""
    return {"xp_mm": 0.0, "yp_mm": 0.0, "cx_mm": FOCAL_MM, "cy_mm": FOCAL_MM, "alpha_rad": 0.0,
            "X0": 0.0, "Y0": 0.0, "Z0": DISTANCE_M, "omega_deg": 0.0, "phi_deg": 0.0, "kappa_deg": 0.0,
            "width_px": W, "height_px": H, "pixel_pitch_mm": PITCH_MM}


def fields(seed=0):
    """{kind: scene dict} of the three fields (module docstring), seeded."""
    rng = np.random.default_rng(seed)
    half_w, half_h = 0.8 * 0.5 * W * PITCH_MM / FOCAL_MM * DISTANCE_M, 0.8 * 0.5 * H * PITCH_MM / FOCAL_MM * DISTANCE_M

    def points(n, spacing):
        out = []
        while len(out) < n:
            p = [rng.uniform(-half_w, half_w), rng.uniform(-half_h, half_h), rng.uniform(-0.2, 0.2)]
            if all(np.hypot(p[0] - q[0], p[1] - q[1]) > spacing for q in out):
                out.append(p)
        return [{"id": k, "X": float(x), "Y": float(y), "Z": float(z)} for k, (x, y, z) in enumerate(out)]

    render = {"engine": "CYCLES", "seed": 0}
    disc = {"name": "degradation-discs", "camera": camera(), "render": render,
            "targets": {"kind": "disc", "size": 0.02, "normal": "camera", "points": points(30, 0.06)}}
    aruco = {"name": "degradation-aruco", "camera": camera(), "render": render,
             "targets": {"kind": "aruco", "size": 0.04, "normal": "camera", "dictionary": "DICT_4X4_50",
                         "points": points(20, 0.1)}}
    board = {"squares_x": 7, "squares_y": 5, "square": 0.04, "marker": 0.03}
    charuco = {"name": "degradation-charuco", "camera": camera(), "render": render,
               "targets": {"kind": "charuco", "dictionary": "DICT_4X4_50", "boards": [
                   {**board, "pose": {"X": -0.16, "Y": 0.0, "Z": 0.0, "omega_deg": 180.0, "phi_deg": 15.0,
                                      "kappa_deg": 0.0}},
                   {**board, "pose": {"X": 0.16, "Y": 0.0, "Z": 0.0, "omega_deg": 180.0, "phi_deg": -15.0,
                                      "kappa_deg": 0.0}}]}}
    return {"disc": disc, "aruco": aruco, "charuco": charuco}


def f_number_for_blur(blur_px, focus_m=1.0):
    """The f-number whose blur circle at the fields' distance is ``blur_px`` across."""
    from dltlab import lens
    from dltlab.core import Iop
    iop = Iop(0.0, 0.0, FOCAL_MM, FOCAL_MM, 0.0)
    at_1 = float(lens.blur_diameter_px(DISTANCE_M, 1.0, focus_m, iop, PITCH_MM))
    return at_1 / blur_px          # the blur is 1 / N of its f/1 value


def settings(quick):
    """[(group, label, {"camera": {...}, "targets": {...}}, jpeg quality or None)]."""
    out = [("ideal", "emissive, ideal", {}, None)]
    noise = [(2000, 2), (2000, 20), (10000, 2), (10000, 20), (50000, 2), (50000, 20)]
    for fw, rn in (noise[::2] if quick else noise):
        out.append(("noise", f"{fw} e-, read {rn} e-", {"camera": {"sensor": {
            "full_well_e": fw, "read_noise_e": rn, "bit_depth": 12, "seed": 0}}}, None))
    for b in ((2,) if quick else (1, 2, 4)):
        out.append(("defocus", f"blur circle {b} px", {"camera": {"aperture": {
            "f_number": f_number_for_blur(b), "focus_distance": 1.0}}}, None))
    exposure = 0.01
    for b in ((2.5,) if quick else (1, 2.5, 5)):
        speed = b * DISTANCE_M / (FOCAL_MM / PITCH_MM * exposure)        # m/s sideways for b px
        out.append(("motion", f"motion blur {b:g} px", {"camera": {"motion": {
            "velocity": [speed, 0.0, 0.0], "exposure_s": exposure, "readout_s": 0.0}}}, None))
    for q in ((50, 90) if quick else (50, 75, 90, 100)):
        out.append(("jpeg", f"JPEG {q}", {}, q))
    out.append(("printed", "printed, sun", {"targets": {"material": "printed"}}, None))
    return out


def scene_with(base, over):
    d = json.loads(json.dumps(base))
    for block, keys in over.items():
        d[block].update(keys)
    return d


def measure(scene_dict, jpeg, tmp):
    """One view of the scene at its declared pose, as a dataset writes it: (count, RMS px,
    mean du, mean dv, render s)."""
    import time
    from dataclasses import replace

    from dltlab import scene_file
    from dltlab.blender import build, camera
    from dltlab.check import regions
    from dltlab.check.observe import detect_targets
    from dltlab.dataset.truth import image_suffix, view_truth
    from dltlab.dataset.worker import render_view
    from dltlab.detect import read_image

    sc = scene_file.validate(scene_dict, scene_dict["name"])
    bscene, cam = build.fresh_scene(sc)
    image = Path(tmp) / f"view{image_suffix(jpeg)}"
    t0 = time.perf_counter()
    render_view(bscene, cam, sc, image, tmp, regions.whole_frame_reason(sc) is not None, 0, jpeg)
    secs = time.perf_counter() - t0
    iop, eop, _ = camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
    dist = camera.read_distortion(cam)
    det, _ = detect_targets(replace(sc, eop=eop), read_image(image))
    truth = {g["id"]: g for g in view_truth(sc, 0, 0, iop, eop, {}, dist, jpeg)["targets"]}
    r = np.array([[u - truth[i]["u"], v - truth[i]["v"]] for i, (u, v) in zip(det.ids, det.uv)
                  if truth[i]["u"] is not None]).reshape(-1, 2)
    if not len(r):
        return 0, float("nan"), float("nan"), float("nan"), secs
    return len(r), float(np.sqrt((r ** 2).sum(1).mean())), float(r[:, 0].mean()), float(r[:, 1].mean()), secs


def rolling_shutter(tmp, quick):
    """The rolling-shutter dataset (module docstring): (count, RMS against the truth, RMS
    against the mid-exposure projection)."""
    d = fields()["disc"]
    d["camera"]["motion"] = {"velocity": [RS["speed_m_s"], 0.0, 0.0], "exposure_s": RS["exposure_s"],
                             "readout_s": RS["readout_s"]}
    d["camera"]["sensor"] = RS["sensor"]
    scene = Path(tmp) / "rolling-shutter.json"
    scene.write_text(json.dumps(d))
    out = Path(tmp) / "rs"
    views = 2 if quick else RS["views"]
    dltlab = str(Path(sys.executable).with_name("dltlab"))
    p = subprocess.run([dltlab, "dataset", "--scene", str(scene), "--views", str(views), "--out", str(out),
                        "--box", "0.2", "--jitter", "0.05"], capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"the rolling-shutter dataset failed: {p.stderr[-500:]}")
    rs, mid = [], []
    for v in range(views):
        t = {g["id"]: g for g in json.loads((out / "views" / f"{v:06d}.json").read_text())["targets"]}
        for x in json.loads((out / "views" / f"{v:06d}.det.json").read_text())["detections"]:
            g = t[x["id"]]
            if g["u"] is None:
                continue
            rs.append([x["u"] - g["u"], x["v"] - g["v"]])
            mid.append([x["u"] - g["u_global"], x["v"] - g["v_global"]])
    rs, mid = np.array(rs), np.array(mid)
    return len(rs), float(np.sqrt((rs ** 2).sum(1).mean())), float(np.sqrt((mid ** 2).sum(1).mean()))


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = ["noise", "defocus", "motion", "jpeg", "printed"]
    fig, axes = plt.subplots(1, len(groups), figsize=(4.0 * len(groups), 3.6), sharey=True)
    for ax, g in zip(axes, groups):
        for k, kind in enumerate(KINDS):
            sel = [r for r in rows if r["kind"] == kind and r["group"] in (g, "ideal")]
            ax.plot(range(len(sel)), [r["rms"] for r in sel], "o-", label=kind, color=f"C{k}")
            ax.set_xticks(range(len(sel)), [r["label"].replace("emissive, ideal", "ideal") for r in sel],
                          rotation=40, ha="right", fontsize=7)
        ax.set_title(g, fontsize=9)
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("detection RMS against the truth, px")
    axes[0].legend(fontsize=8)
    fig.suptitle("detections against the exact truth, one view per field and setting", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def docs_table(rows):
    from _docs import markdown_table
    labels = list(dict.fromkeys(r["label"] for r in rows))
    by = {(r["kind"], r["label"]): r for r in rows}
    out = []
    for lab in labels:
        cells = [lab]
        for kind in KINDS:
            r = by.get((kind, lab))
            cells.append("–" if r is None else f"{r['n']} / {r['rms']:.4f} / {r['du']:+.4f}, {r['dv']:+.4f}")
        out.append(cells)
    return markdown_table(["setting", *(f"{k}: n / RMS / mean u, v" for k in KINDS)], out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--plot", type=Path, default=PLOT)
    a = ap.parse_args(argv)
    kinds = ("disc",) if a.quick else KINDS
    base = fields()
    rows = []
    print(f"{'field':<8} {'setting':<26} {'n':>4} {'RMS px':>8} {'mean u':>8} {'mean v':>8} {'render s':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in kinds:
            for group, label, over, jpeg in settings(a.quick):
                n, rms, du, dv, secs = measure(scene_with(base[kind], over), jpeg, tmp)
                rows.append({"kind": kind, "group": group, "label": label, "n": n, "rms": rms, "du": du, "dv": dv})
                print(f"{kind:<8} {label:<26} {n:4d} {rms:8.4f} {du:+8.4f} {dv:+8.4f} {secs:8.2f}", flush=True)
        empty = [f"{r['kind']}: {r['label']}" for r in rows if r["n"] == 0]
        if empty:       # a field nothing is found in measures nothing: say so, write no table
            raise SystemExit(f"no target detected in {len(empty)} run(s): {'; '.join(empty)}")
        defocus = [r for r in rows if r["group"] == "defocus"]
        worst = max(defocus, key=lambda r: max(abs(r["du"]), abs(r["dv"])))
        print(f"defocus: largest |mean residual| {max(abs(worst['du']), abs(worst['dv'])):.4f} px "
              f"({worst['kind']}, {worst['label']})")
        if not a.quick:
            plot(rows, a.plot)
            print(f"plot: {a.plot}")
        n, rms, mid = rolling_shutter(tmp, a.quick)
    print(f"rolling-shutter dataset: {n} detections in {2 if a.quick else RS['views']} views")
    from _docs import documented_run, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a, ignore=("plot",)):
        write_table("benchmarks/degradation", "degradation", docs_table(rows))
    print(f"rs_global_rms_px={mid:.4f}")
    print(f"rs_truth_rms_px={rms:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
