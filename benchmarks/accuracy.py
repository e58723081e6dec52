"""Accuracy of the closed loop on the shipped scenes, per engine and sample count.

For each scene and engine it runs the whole loop (render, detection, DLT, refinement) and
prints the detection RMS against the true projection and every parameter's error and
error/sigma; then the noise-free loop (true projections instead of detections: the
largest relative error, which shows the mapping exact); then the default scene's speed
through the command itself (wall time, render call, the share outside the render).

    python benchmarks/accuracy.py [--quick]     (--quick: the default settings, Cycles only)

The sampling is each scene's own (the shipped scenes give none: the defaults, Cycles'
adaptive sampling, ``scene_file.DEFAULT_*``), then fixed 16 and 64 samples and Workbench.
``render_s`` and ``outside_s`` are the check's own ``timing_s``: the render call, and the
rest of the run (scene build, detection, estimation, report, overlay). A run with the
default arguments (not --quick) writes the detection RMS table into
docs/benchmarks/check.md (``_docs.write_table``).
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from dltlab import scene_file
from dltlab.check import loop, report

ROOT = Path(__file__).resolve().parents[1]
SCENES = ["seed-exp1", "seed-exp2", "closerange-aruco", "skew-camera"]
# the docs table's rows and columns (docs/benchmarks/check.md, "Accuracy")
SCENE_LABELS = {"seed-exp1": "seed-exp1 (discs)", "seed-exp2": "seed-exp2 (discs)",
                "closerange-aruco": "closerange-aruco (120 markers)", "skew-camera": "skew-camera (discs, OSL camera)"}
CONFIG_LABELS = {("CYCLES", None): "default", ("CYCLES", 16): "Cycles 16", ("CYCLES", 64): "Cycles 64",
                 ("BLENDER_WORKBENCH", 1): "Workbench"}


def run(name, engine, samples, noise_free=False):
    with tempfile.TemporaryDirectory() as out:
        return loop.run_check(ROOT / "scenes" / f"{name}.json", out, noise_free=noise_free, progress=False,
                              engine=engine, samples=samples)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    # None: the scene's own settings (the shipped scenes give none: the defaults, adaptive sampling)
    configs = [("CYCLES", None)] if a.quick else [("CYCLES", None), ("CYCLES", 16), ("CYCLES", 64),
                                                  ("BLENDER_WORKBENCH", 1)]
    print(f"{'scene':<18} {'engine':<18} {'sampling':<50} {'targets':>8} {'det_rms_px':>10} {'det_max_px':>10} "
          f"{'render_s':>8} {'outside_s':>9}  pass")
    details = []
    rms = {}                 # (scene, engine, samples): detection RMS px, for the docs table
    for name in SCENES:
        sc = scene_file.load(ROOT / "scenes" / f"{name}.json")
        for engine, samples in configs:
            if engine != "CYCLES" and sc.blender_camera == "custom":
                print(f"{name:<18} {engine:<18} {'-':<50} (alpha != 0 needs the custom OSL camera: Cycles only)")
                continue
            rep = run(name, engine, samples)
            t = rep["targets"]
            how = report.render_text(rep["render"]) if engine == "CYCLES" else "32 AA samples"
            ts = rep["timing_s"]
            print(f"{name:<18} {engine:<18} {how:<50} {t['detected']:>4}/{t['declared']:<3} "
                  f"{rep['detection_rms_px']:>10.4f} {rep['detection_max_px']:>10.4f} {ts['render']:8.2f} "
                  f"{ts['outside_render']:9.2f}  {rep['pass']}")
            details.append((name, engine, how, rep))
            rms[name, engine, samples] = rep["detection_rms_px"]
    print("\nparameter errors (recovered - Blender truth) and error/sigma")
    for name, engine, samples, rep in details:
        print(f"-- {name}, {engine} {samples}: " + ("PASS" if rep["pass"] else "FAIL " + "; ".join(rep["failures"])))
        p = rep["parameters"]
        for k, r in p.items():
            print(f"   {k:<10} error {r['error']:+.3e}  sigma {r['sigma']:.3e}  "
                  f"error/sigma {r['error_over_sigma']:+6.2f}")
        if name == "closerange-aruco":
            sc = scene_file.load(ROOT / "scenes" / f"{name}.json")
            pp = max(abs(p["xp_mm"]["error"]), abs(p["yp_mm"]["error"])) / sc.pitch_mm
            rel = max(abs(p["cx_mm"]["error"]) / p["cx_mm"]["truth"], abs(p["cy_mm"]["error"]) / p["cy_mm"]["truth"])
            ang = max(abs(p[k]["error"]) for k in ("omega_deg", "phi_deg", "kappa_deg"))
            worst = max(abs(r["error_over_sigma"]) for r in p.values())
            print(f"   close-range goals: principal point error {pp:.4f} px (<= 0.05), cx/cy relative error "
                  f"{rel:.2e} (<= 1e-4), angles {ang:.2e} deg (<= 0.002), max |error/sigma| {worst:.2f} (<= 3)")
    print("\nnoise-free loop (true projections of Blender's camera instead of detections)")
    for name in SCENES:
        rep = run(name, None, None, noise_free=True)
        worst = max(abs(r["error"]) / max(1.0, abs(r["truth"])) for r in rep["parameters"].values())
        print(f"   {name:<18} largest relative error {worst:.2e}")
    print("\ndefault scene through the command (dltlab check, built-in seed-exp1)")
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        p = subprocess.run([str(Path(sys.executable).with_name("dltlab")), "check", "--out", out, "--json"],
                           capture_output=True, text=True)
        wall = time.perf_counter() - t
        rep = json.loads(p.stdout)
    render = rep["timing_s"]["render"]
    print(f"   wall {wall:.2f} s, render call {render:.2f} s, outside the render {wall - render:.2f} s "
          f"({100 * (wall - render) / wall:.1f} %), pass {rep['pass']}")
    from _docs import documented_run, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a):
        write_table("benchmarks/check", "accuracy", docs_table(rms, configs))
    return 0


def docs_table(rms, configs):
    """The detection RMS per scene and sampling, as docs/benchmarks/check.md shows it; a
    scene a configuration skipped (Workbench on the OSL camera) says why."""
    from _docs import markdown_table

    rows = [[SCENE_LABELS.get(name, name)] + [f"{rms[name, e, s]:.4f}" if (name, e, s) in rms
                                              else "– (the OSL camera is Cycles only)" for e, s in configs]
            for name in SCENES]
    return markdown_table(["scene"] + [CONFIG_LABELS[c] for c in configs], rows)


if __name__ == "__main__":
    sys.exit(main())
