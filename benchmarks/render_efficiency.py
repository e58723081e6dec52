"""Accuracy per render-second: the region path against whole frames, and Cycles' sampling
settings against detection accuracy.

Every run is ``dltlab check``'s own loop (``check.loop.check_steps``: render, detection, the
comparison with the true projection of Blender's camera as read back, disc centres
corrected for eccentricity) on a freshly built scene. Render seconds are the render calls'
(``timing_s.render``); on the region path they are split into the regions' renders and the
coarse pass (``render_path.coarse_pass.seconds``), which does not depend on the sampling.

1. Region path against whole frames (``--full-frame``), on every shipped scene (scenes/*.json
   but the rig's), at the shipped default sampling: render seconds, the check's total,
   detection RMS, mean residual (bias) and count of each path side by side, the regions'
   count and share of the frame, and the region run's time by stage outside the render
   (``timing_s.stages``). ``region_speedup_min`` is the smallest full-frame / region render
   time over them; residuals must agree (the composite is the whole frame's pixels).
2. Sampling settings on the region path, on four scenes (discs, ArUco, OSL skew, ChArUco):
   * fixed samples: 16, 64 (64 is the reference), 256;
   * adaptive sampling (``render.adaptive_threshold``, ``min_samples``, ``samples`` the most);
   * the pixel filter width (Blackman-Harris, 1.5 px by default) at fixed 16 samples;
   * the tile size and the thread count at the shipped default;
   * persistent data across views: the discs scene rendered from 4 camera poses, the camera
     alone moved between them (a dataset's views), with ``use_persistent_data`` off and on.

It prints the tables, writes a Pareto plot (region render seconds against RMS, one panel per
scene; ``docs/images/render_efficiency.png``) and chooses a default: among the adaptive
settings, the fastest in total that is as accurate as fixed 64 on every scene (an RMS at
most EQUAL_RMS_TOLERANCE above fixed-64's; if none is, the most accurate). The last lines:
``default_max_abs_mean_residual_px`` (the shipped default's largest |mean residual| over the
shipped scenes), ``region_speedup_min=N`` and ``equal_accuracy_speedup=N``: fixed-64's
region render time divided by the shipped default's (``scene_file.DEFAULT_*``), the
regions' renders alone, summed over the four scenes where the default is as accurate (the
line before gives it with the coarse pass counted in both). A run with the default
arguments (any --plot) writes its tables into docs/benchmarks/check.md
(``_docs.write_table``).

    python benchmarks/render_efficiency.py [--scenes seed-exp1 ...] [--plot PATH] [--quick]

About 10 minutes on 2 cores (--quick: fewer settings and no whole frames but seed-exp1's).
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


def check(sc, bscene, cam, tmp, full_frame=False):
    """``dltlab check``'s own loop on a built scene (the region path unless ``full_frame``):
    (report, the render calls' seconds, those of the coarse pass). The truth is Blender's
    camera as read back, and disc centres are corrected for eccentricity, as in the check."""
    from dltlab.check import loop
    rep = loop.finish(loop.check_steps(sc, bscene, cam, Path(tmp) / "out", full_frame=full_frame))
    coarse = rep["render_path"].get("coarse_pass", {}).get("seconds", 0.0)
    return rep, rep["timing_s"]["render"], coarse


def summary(rep):
    r = np.array([[x["du_px"], x["dv_px"]] for x in rep.get("residuals", [])]).reshape(-1, 2)
    return rep["detection_rms_px"], r.mean(axis=0), len(r)


def measure(name, over, t, tmp, full_frame=False):
    """One check of scene ``name`` with the render overrides ``over`` and the tweaks ``t``:
    {"s": the regions' (or the whole frame's) render seconds, "coarse": the coarse pass's,
    "total": the check's, "rms", "mean", "n", the sampling, "path": the report's render_path,
    "stages": timing_s.stages}."""
    import time

    from dltlab.blender import build
    t0 = time.perf_counter()
    sc = scene_with(name, over)
    bscene, cam = build.fresh_scene(sc)
    tweak(bscene, t)
    build_s = time.perf_counter() - t0
    rep, secs, coarse = check(sc, bscene, cam, tmp, full_frame)
    rms, mean, n = summary(rep)
    stages = dict(rep["timing_s"]["stages"])
    stages["scene"] += build_s
    return {"s": secs - coarse, "coarse": coarse, "total": rep["timing_s"]["total"] + build_s, "rms": rms,
            "mean": mean, "n": n, "samples": sc.samples, "threshold": sc.adaptive_threshold,
            "min_samples": sc.min_samples, "path": rep["render_path"], "stages": stages,
            "residuals": rep.get("residuals")}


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
            rep, s_, _ = check(replace(sc, eop=eop), bscene, cam, tmp)
            secs.append(s_)
            rms.append(rep["detection_rms_px"])
        out[on] = (secs, rms)
    return out


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter, LogLocator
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
        for axis in (ax.xaxis, ax.yaxis):      # labels at 2 and 5 only: all of them overlap
            axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
            axis.set_minor_formatter(FormatStrFormatter("%g"))
            axis.set_major_formatter(FormatStrFormatter("%g"))
        ax.set_title(sc, fontsize=9)
        ax.set_xlabel("region render s (coarse pass apart)")
        ax.set_ylabel("detection RMS px")
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("render seconds against detection RMS (circles: fixed, squares: adaptive, red: default)",
                 fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def shipped_scenes():
    """Every shipped scene the check takes: scenes/*.json but the rig's (``dltlab rig``)."""
    return sorted(p.stem for p in (ROOT / "scenes").glob("*.json") if not p.stem.startswith("rig-"))


def region_against_whole(names, tmp):
    """{scene: (region run, whole-frame run)} at the shipped default (``measure``)."""
    out = {}
    for name in names:
        out[name] = (measure(name, {}, {}, tmp), measure(name, {}, {}, tmp, full_frame=True))
        r, w = out[name]
        same = "identical" if r["residuals"] == w["residuals"] else "DIFFER"
        print(f"{name:<19} {r['s'] + r['coarse']:8.2f} {r['coarse']:6.2f} {w['s']:9.2f} {r['total']:7.2f} "
              f"{w['total']:7.2f} {w['s'] / (r['s'] + r['coarse']):7.1f} {r['path']['regions']['count']:4d} "
              f"{100 * r['path']['regions']['share']:7.3f} {r['rms']:8.4f} {w['rms']:8.4f} "
              f"{r['mean'][0]:+8.4f} {r['mean'][1]:+8.4f} {same:>9}", flush=True)
    return out


def stages_line(name, m):
    st = m["stages"]
    outside = m["total"] - m["s"] - m["coarse"]
    return (f"{name:<19} {st['scene']:6.2f} {st['detection']:9.2f} {st['analysis']:8.2f} {st['report']:6.2f} "
            f"{outside:8.2f} {m['total']:6.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="+", default=SCENES, choices=SCENES,
                    help="the scenes of the sampling sweep")
    ap.add_argument("--plot", type=Path, default=PLOT)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    from dltlab import scene_file as sf
    default = (f"samples {sf.DEFAULT_SAMPLES}, adaptive threshold {sf.DEFAULT_ADAPTIVE_THRESHOLD:g}, "
               f"min samples {sf.DEFAULT_MIN_SAMPLES}")
    print(f"the shipped default: {default}")
    shipped = ["seed-exp1"] if a.quick else shipped_scenes()
    with tempfile.TemporaryDirectory() as tmp:
        print("\n1. the region path against whole frames (--full-frame), shipped default; seconds, px")
        print(f"{'scene':<19} {'region':>8} {'coarse':>6} {'whole':>9} {'check':>7} {'check':>7} {'speedup':>7} "
              f"{'regs':>4} {'share %':>7} {'RMS reg':>8} {'RMS whl':>8} {'mean u':>8} {'mean v':>8} "
              f"{'residuals':>9}")
        paired = region_against_whole(shipped, tmp)
        print("\n   the region runs outside the render, by stage (s): scene = building the Blender scene and "
              "reading its camera back")
        print(f"{'scene':<19} {'scene':>6} {'detection':>9} {'analysis':>8} {'report':>6} {'outside':>8} "
              f"{'total':>6}")
        for name, (r, _) in paired.items():
            print(stages_line(name, r))

        print("\n2. sampling settings on the region path (render s: the regions' renders, the coarse pass apart)")
        print(f"{'scene':<17} {'setting':<24} {'samples':>7} {'render s':>8} {'coarse':>6} {'targets':>7} "
              f"{'RMS px':>8} {'mean u':>8} {'mean v':>8}")
        rows = []
        for name in a.scenes:
            for setting, (over, t) in settings(a.quick).items():
                m = measure(name, over, t, tmp)
                rows.append((name, setting, m))
                label = (f"{m['samples']}" if not m["threshold"] else f"<={m['samples']}")
                print(f"{name:<17} {setting:<24} {label:>7} {m['s']:8.3f} {m['coarse']:6.2f} {m['n']:7d} "
                      f"{m['rms']:8.4f} {m['mean'][0]:+8.4f} {m['mean'][1]:+8.4f}", flush=True)
        pers = persistent(a.scenes[0], tmp)
    for on, (secs, rms) in pers.items():
        print(f"persistent data {'on ' if on else 'off'} ({a.scenes[0]}, 4 views, the camera moved, region path): "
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
        print(f"  {n:<17} default {d[n]['s']:6.3f} s RMS {d[n]['rms']:.4f}; fixed 64 {ref[n]['s']:6.3f} s "
              f"RMS {ref[n]['rms']:.4f}; speed-up {ref[n]['s'] / d[n]['s']:.2f}"
              f"{'' if n in ok else '  (default less accurate: not counted)'}")
    speedup = sum(ref[n]["s"] for n in ok) / sum(d[n]["s"] for n in ok) if ok else float("nan")
    with_coarse = (sum(ref[n]["s"] + ref[n]["coarse"] for n in ok) / sum(d[n]["s"] + d[n]["coarse"] for n in ok)
                   if ok else float("nan"))
    bias = max(float(np.abs(r["mean"]).max()) for r, _ in paired.values())
    worst = max(paired, key=lambda n: float(np.abs(paired[n][0]["mean"]).max()))
    region_speedup = min(w["s"] / (r["s"] + r["coarse"]) for r, w in paired.values())
    slowest = min(paired, key=lambda n: paired[n][1]["s"] / (paired[n][0]["s"] + paired[n][0]["coarse"]))
    print(f"equal_accuracy_speedup with the coarse pass counted in both: {with_coarse:.2f}")
    print(f"largest |mean residual| of the default: {worst}")
    print(f"smallest region speed-up: {slowest} (regions and coarse pass against the whole frame)")
    print(f"default_max_abs_mean_residual_px={bias:.4f}")
    print(f"region_speedup_min={region_speedup:.2f}")
    print(f"equal_accuracy_speedup={speedup:.2f}")
    from _docs import documented_run, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a, ignore=("plot",)):
        write_table("benchmarks/check", "render-efficiency", docs_table(by, a.scenes))
        write_table("benchmarks/check", "region-path", region_table(paired))
    return 0


def region_table(paired):
    """Region path against whole frames per shipped scene (``region_against_whole``)."""
    from _docs import markdown_table
    rows = []
    for n, (r, w) in paired.items():
        rows.append([n, f"{r['path']['regions']['count']}", f"{100 * r['path']['regions']['share']:.3g}",
                     f"{r['s']:.2f} + {r['coarse']:.2f}", f"{w['s']:.2f}", f"{w['s'] / (r['s'] + r['coarse']):.1f}",
                     f"{r['total']:.2f}", f"{w['total']:.2f}", f"{r['rms']:.4f}",
                     f"{r['mean'][0]:+.4f}, {r['mean'][1]:+.4f}",
                     "identical" if r["residuals"] == w["residuals"] else "differ",
                     f"{r['total'] - r['s'] - r['coarse']:.2f}"])
    return markdown_table(["scene", "regions", "share %", "region render s (+ coarse)", "whole frame s",
                           "speed-up", "check s", "check s, whole", "RMS px", "mean u, v px", "residuals",
                           "outside render s"], rows)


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
    rows = [[label or default, *(f"{by[s][n]['s']:.3f} / {by[s][n]['rms']:.4f}" for n in scenes)]
            for s, label in DOCS_ROWS.items()]
    return markdown_table(["setting", f"{scenes[0]} s / RMS", *scenes[1:]], rows)


if __name__ == "__main__":
    sys.exit(main())
