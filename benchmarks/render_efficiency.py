"""Accuracy per render-second: Cycles' sampling settings against detection accuracy.

For each scene (the shipped discs, ArUco, OSL-skew and ChArUco scenes) and each setting it
builds the scene and runs ``dltlab check``'s own loop on it (``check.loop.check_steps``:
render, detection, the comparison with the true projection of Blender's camera as read
back, disc centres corrected for eccentricity). It reports the render call's seconds, the
detection RMS and the mean residual vector (the bias), in px.

Settings swept:
* fixed samples: 16, 64 (64 is the reference) and 256;
* adaptive sampling (``render.adaptive_threshold``, ``min_samples``, ``samples`` the most);
* the pixel filter width (Blackman-Harris, 1.5 px by default) at fixed 16 samples;
* the tile size and the thread count at the shipped default;
* persistent data across views: the discs scene rendered from 4 camera poses, the camera
  alone moved between them (a dataset's views), with ``use_persistent_data`` off and on.

It prints a table, writes a Pareto plot (render seconds against RMS, one panel per scene;
``docs/images/render_efficiency.png``) and chooses a default: among the adaptive settings,
the fastest in total that is as accurate as fixed 64 on every scene (an RMS at most
EQUAL_RMS_TOLERANCE above fixed-64's; if none is, the most accurate). The last line is
``equal_accuracy_speedup=N``: fixed-64's render time divided by the shipped default's
(``scene_file.DEFAULT_*``), summed over the scenes where the default is as accurate; the
line before it gives the largest |mean residual| of the default. A run with the default
arguments (any --plot) writes a selection of the table (``DOCS_ROWS``) into
docs/benchmarks/check.md (``_docs.write_table``).

    python benchmarks/render_efficiency.py [--scenes seed-exp1 ...] [--plot PATH] [--quick]

About 12 minutes on 2 cores (--quick: fewer settings, about 6 minutes).
"""

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENES = ["seed-exp1", "closerange-aruco", "skew-camera", "charuco-pair"]
REFERENCE = "fixed 64"
# "as accurate as fixed 64": an RMS at most 2 % above its. Where sampling noise is no longer the
# limit the RMS moves by about that between settings (ChArUco's corners: 0.0154-0.0156 px from
# 64 to 512 samples), and a strict comparison would turn on it.
EQUAL_RMS_TOLERANCE = 0.02
PLOT = ROOT / "docs" / "images" / "render_efficiency.png"


def settings(quick):
    """{name: (render block overrides, bpy tweaks)}."""
    s = {
        "fixed 16": ({"samples": 16, "adaptive_threshold": 0}, {}),
        REFERENCE: ({"samples": 64, "adaptive_threshold": 0}, {}),
        "fixed 256": ({"samples": 256, "adaptive_threshold": 0}, {}),
        "adaptive 32/0.01/4": ({"samples": 32, "adaptive_threshold": 0.01, "min_samples": 4}, {}),
        "adaptive 64/0.02/4": ({"samples": 64, "adaptive_threshold": 0.02, "min_samples": 4}, {}),
        "adaptive 64/0.01/4": ({"samples": 64, "adaptive_threshold": 0.01, "min_samples": 4}, {}),
        "adaptive 128/0.005/4": ({"samples": 128, "adaptive_threshold": 0.005, "min_samples": 4}, {}),
        "adaptive 256/0.005/4": ({"samples": 256, "adaptive_threshold": 0.005, "min_samples": 4}, {}),
        "adaptive 256/0.005/16": ({"samples": 256, "adaptive_threshold": 0.005, "min_samples": 16}, {}),
        "adaptive 512/0.002/8": ({"samples": 512, "adaptive_threshold": 0.002, "min_samples": 8}, {}),
        "fixed 16, filter 1.0": ({"samples": 16, "adaptive_threshold": 0}, {"filter_width": 1.0}),
        "fixed 16, filter 2.0": ({"samples": 16, "adaptive_threshold": 0}, {"filter_width": 2.0}),
        "default, tile 256": ({}, {"tile_size": 256}),
        "default, 1 thread": ({}, {"threads": 1}),
        "default": ({}, {}),
    }
    if quick:
        for k in ("fixed 256", "adaptive 256/0.005/16", "adaptive 512/0.002/8", "fixed 16, filter 2.0",
                  "default, tile 256"):
            s.pop(k)
    return s


def scene_with(name, over):
    from dltlab import scene_file
    data = json.loads((ROOT / "scenes" / f"{name}.json").read_text())
    render = {k: v for k, v in data["render"].items() if k not in ("samples", "adaptive_threshold", "min_samples")}
    data["render"] = {**render, **over}
    return scene_file.validate(data, name)


def tweak(bscene, t):
    c = bscene.cycles
    if "filter_width" in t:
        c.filter_width = t["filter_width"]
    if "tile_size" in t:
        c.use_auto_tile = True
        c.tile_size = t["tile_size"]
    if "threads" in t:
        bscene.render.threads_mode = "FIXED"
        bscene.render.threads = t["threads"]


def check(sc, bscene, cam, tmp):
    """``dltlab check``'s own loop on a built scene: (report, render seconds). The truth is
    Blender's camera as read back, and disc centres are corrected for eccentricity, as in
    the check."""
    from dltlab.check import loop
    rep = loop.finish(loop.check_steps(sc, bscene, cam, Path(tmp) / "out"))
    return rep, rep["timing_s"]["render"]


def summary(rep):
    r = np.array([[x["du_px"], x["dv_px"]] for x in rep.get("residuals", [])]).reshape(-1, 2)
    return rep["detection_rms_px"], r.mean(axis=0), len(r)


def measure(name, over, t, tmp):
    from dltlab.blender import build
    sc = scene_with(name, over)
    bscene, cam = build.fresh_scene(sc)
    tweak(bscene, t)
    rep, secs = check(sc, bscene, cam, tmp)
    rms, mean, n = summary(rep)
    return {"s": secs, "rms": rms, "mean": mean, "n": n, "samples": sc.samples,
            "threshold": sc.adaptive_threshold, "min_samples": sc.min_samples}


def persistent(name, tmp, views=4):
    """Seconds per view over ``views`` poses (the camera yawed about its target), with
    persistent data off and on, at the shipped default; and the detection RMS of each."""
    from dataclasses import replace

    from dltlab.blender import build
    from dltlab.core import Eop
    sc = scene_with(name, {})
    out = {}
    for on in (False, True):
        bscene, cam = build.fresh_scene(sc)
        bscene.render.use_persistent_data = on
        secs, rms = [], []
        for k in range(views):
            e = sc.eop
            eop = Eop(e.X0, e.Y0, e.Z0, e.omega_rad, e.phi_rad, e.kappa_rad + np.radians(5.0 * k))
            build.move_camera(cam, eop, sc)
            rep, s_ = check(replace(sc, eop=eop), bscene, cam, tmp)
            secs.append(s_)
            rms.append(rep["detection_rms_px"])
        out[on] = (secs, rms)
    return out


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    scenes = list(dict.fromkeys(r[0] for r in rows))
    fig, axes = plt.subplots(1, len(scenes), figsize=(4.2 * len(scenes), 4.0), squeeze=False)
    for ax, sc in zip(axes[0], scenes):
        for scn, setting, m in rows:
            if scn != sc:
                continue
            kind = "o" if setting.startswith("fixed") else "s" if setting.startswith("adaptive") else "^"
            ax.plot(m["s"], m["rms"], kind, color="C3" if setting == "default" else "C0")
            ax.annotate(setting, (m["s"], m["rms"]), fontsize=6, xytext=(3, 2), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(sc, fontsize=9)
        ax.set_xlabel("render s")
        ax.set_ylabel("detection RMS px")
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("render seconds against detection RMS (circles: fixed, squares: adaptive, red: default)",
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="+", default=SCENES, choices=SCENES)
    ap.add_argument("--plot", type=Path, default=PLOT)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    from dltlab import scene_file as sf
    default = (f"samples {sf.DEFAULT_SAMPLES}, adaptive threshold {sf.DEFAULT_ADAPTIVE_THRESHOLD:g}, "
               f"min samples {sf.DEFAULT_MIN_SAMPLES}")
    print(f"the shipped default: {default}")
    print(f"{'scene':<17} {'setting':<24} {'samples':>7} {'render s':>8} {'targets':>7} {'RMS px':>8} "
          f"{'mean u':>8} {'mean v':>8}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.scenes:
            for setting, (over, t) in settings(a.quick).items():
                m = measure(name, over, t, tmp)
                rows.append((name, setting, m))
                label = (f"{m['samples']}" if not m["threshold"] else f"<={m['samples']}")
                print(f"{name:<17} {setting:<24} {label:>7} {m['s']:8.2f} {m['n']:7d} {m['rms']:8.4f} "
                      f"{m['mean'][0]:+8.4f} {m['mean'][1]:+8.4f}", flush=True)
        pers = persistent(a.scenes[0], tmp)
    for on, (secs, rms) in pers.items():
        print(f"persistent data {'on ' if on else 'off'} ({a.scenes[0]}, 4 views, the camera moved): "
              f"{np.mean(secs):.2f} s per view (first {secs[0]:.2f}, then {np.mean(secs[1:]):.2f}); "
              f"RMS {' '.join(f'{r:.4f}' for r in rms)}")
    plot(rows, a.plot)
    print(f"plot: {a.plot}")

    by = {}
    for name, setting, m in rows:
        by.setdefault(setting, {})[name] = m
    ref = by[REFERENCE]
    def as_good(m, n):
        return m["rms"] <= (1 + EQUAL_RMS_TOLERANCE) * ref[n]["rms"]
    good = [s for s in by if s.startswith("adaptive") and all(as_good(by[s][n], n) for n in a.scenes)]
    if good:
        chosen = min(good, key=lambda s: sum(by[s][n]["s"] for n in a.scenes))
    else:
        chosen = min((s for s in by if s.startswith("adaptive")),
                     key=lambda s: max(by[s][n]["rms"] / ref[n]["rms"] for n in a.scenes))
    why = ("as accurate as fixed 64 on every scene" if good else
           "none is as accurate as fixed 64 everywhere: the most accurate")
    print(f"chosen: {chosen} ({why})")
    d = by["default"]
    ok = [n for n in a.scenes if as_good(d[n], n)]
    for n in a.scenes:
        print(f"  {n:<17} default {d[n]['s']:6.2f} s RMS {d[n]['rms']:.4f}; fixed 64 {ref[n]['s']:6.2f} s "
              f"RMS {ref[n]['rms']:.4f}; speed-up {ref[n]['s'] / d[n]['s']:.2f}"
              f"{'' if n in ok else '  (default less accurate: not counted)'}")
    bias = max(float(np.abs(d[n]["mean"]).max()) for n in a.scenes)
    print(f"default_max_abs_mean_residual_px={bias:.4f}")
    speedup = sum(ref[n]["s"] for n in ok) / sum(d[n]["s"] for n in ok) if ok else float("nan")
    print(f"equal_accuracy_speedup={speedup:.2f}")
    from _docs import documented_run, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a, ignore=("plot",)):
        write_table("benchmarks/check", "render-efficiency", docs_table(by, a.scenes))
    return 0


# the settings docs/benchmarks/check.md shows ("a selection from its table"), with their labels there;
# "default" is the shipped default's own run, labelled by its settings
DOCS_ROWS = {"fixed 16": "fixed 16", REFERENCE: f"{REFERENCE} (reference)", "fixed 256": "fixed 256",
             "adaptive 64/0.01/4": "adaptive 64, 0.01, min 4", "default": None,
             "adaptive 256/0.005/4": "adaptive 256, 0.005, min 4",
             "adaptive 512/0.002/8": "adaptive 512, 0.002, min 8",
             "fixed 16, filter 1.0": "fixed 16, filter width 1.0 px",
             "fixed 16, filter 2.0": "fixed 16, filter width 2.0 px",
             "default, tile 256": "default, tile 256", "default, 1 thread": "default, 1 thread"}


def docs_table(by, scenes):
    """Render seconds / detection RMS per setting and scene for ``DOCS_ROWS``."""
    from _docs import markdown_table

    from dltlab import scene_file as sf
    default = (f"**adaptive {sf.DEFAULT_SAMPLES}, {sf.DEFAULT_ADAPTIVE_THRESHOLD:g}, min {sf.DEFAULT_MIN_SAMPLES} "
               "(default)**")
    rows = [[label or default, *(f"{by[s][n]['s']:.2f} / {by[s][n]['rms']:.4f}" for n in scenes)]
            for s, label in DOCS_ROWS.items()]
    return markdown_table(["setting", f"{scenes[0]} s / RMS", *scenes[1:]], rows)


if __name__ == "__main__":
    sys.exit(main())
