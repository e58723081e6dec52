"""Dataset throughput, memory, frames per minute at equal accuracy, and re-synchronisation.

In one run, on a 1280x800 disc scene (``tests/data/small-discs.json`` enlarged, 24 discs on
three levels), one worker:
  1. 20 views through ``dltlab dataset`` at the shipped render default, and the same 20
     renders through a minimal plain bpy script with the same scene, poses and settings but
     no ground truth or detection; both as whole processes (bpy start-up included). Frames
     per minute for both, and their ratio.
  2. The peak RSS of one worker after 5 and after 50 views (the worker run in this
     process, its progress queue recording ru_maxrss).
  3. Frames per minute at equal detection accuracy: 10 views through ``dltlab dataset``
     at each of the sampling settings below (4 for fixed 128 and 256), each a whole process. The detection RMS is
     taken over every detection of every view against the view's stored true projection,
     with each disc's eccentricity (the ellipse centre's offset from the centre's image,
     computed from the view's true DLT) removed, so that it measures the render and the
     detector alone. The old default is fixed 16 samples. Two comparisons at equal RMS
     (within EQUAL_RMS_TOLERANCE): at fixed 16's RMS, the fastest setting swept against
     fixed 16; and ``equal_rms_fpm_ratio``, at the default's RMS: the default's frames per
     minute divided by those of the fastest fixed sample count (the old kind of setting)
     that is as accurate.
  4. Between views only the camera moves. The worker's loop (move the camera, render one
     still) with Cycles' persistent data off and on, and the views rendered as the frames
     of one animation (the camera keyframed, persistent data on), interleaved over ROUNDS
     rounds of 6 views; the render seconds per view (median of the rounds), and whether the
     images are identical to the worker's.
The last line is ``throughput_ratio=<dataset fpm / plain fpm>`` (part 1). A run of part 3
with the default --equal-views writes its table into docs/benchmarks/dataset.md
(``_docs.write_table``).

    python benchmarks/dataset_throughput.py [--views 20] [--memory-views 50] [--equal-views 10]

About 11 minutes on 2 cores.
"""

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EQUAL_RMS_TOLERANCE = 0.02     # as in render_efficiency.py: RMS at most 2 % above the reference
ROUNDS = 3
OLD_DEFAULT = "fixed 16"
SETTINGS = {                   # render-block overrides; {} is the shipped default
    OLD_DEFAULT: {"samples": 16, "adaptive_threshold": 0},
    "adaptive 16/0.02/4": {"samples": 16, "adaptive_threshold": 0.02, "min_samples": 4},
    "adaptive 32/0.05/4": {"samples": 32, "adaptive_threshold": 0.05, "min_samples": 4},
    "adaptive 32/0.02/4": {"samples": 32, "adaptive_threshold": 0.02, "min_samples": 4},
    "default (128/0.005/4)": {},
    "fixed 128": {"samples": 128, "adaptive_threshold": 0},
    "fixed 256": {"samples": 256, "adaptive_threshold": 0},
}
DEFAULT = "default (128/0.005/4)"
SLOW = {"fixed 128": 4, "fixed 256": 4}   # views for the slow settings (9 and 18 s a view here)

PLAIN = r"""
import json, sys, bpy
from dltlab import scene_file
from dltlab.blender import build, camera
from dltlab.dataset.config import plan
cfg = json.load(open(sys.argv[1]))
sc = scene_file.validate(cfg["scene"], "bench")
bscene, cam = build.fresh_scene(sc)
for v in range(cfg["views"]):
    eop, _ = plan(sc, cfg, v)
    camera.set_pose(cam, eop, sc.origin)
    bpy.context.view_layer.update()
    camera.clip_to(cam, sc.points - sc.origin)
    bscene.render.filepath = f"{sys.argv[2]}/{v:06d}.png"
    bpy.ops.render.render(write_still=True)
"""


def scene_1280(render=None):
    d = json.loads((ROOT / "tests" / "data" / "small-discs.json").read_text())
    d["name"] = "bench-1280x800"
    d["camera"].update(width_px=1280, height_px=800, pixel_pitch_mm=0.02)
    d["render"] = {"engine": "CYCLES", "seed": 0, **(render or {})}
    return d


def run_dataset(scene, views, out):
    """Seconds of a whole ``dltlab dataset`` process writing ``views`` views of ``scene``."""
    dltlab = str(Path(sys.executable).with_name("dltlab"))
    path = out.with_suffix(".scene.json")
    path.write_text(json.dumps(scene))
    t = time.perf_counter()
    subprocess.run([dltlab, "dataset", "--scene", str(path), "--views", str(views), "--out", str(out), "--json"],
                   check=True, capture_output=True)
    return time.perf_counter() - t


def detection_residuals(ds):
    """(N, 2) px: every detection of the dataset ``ds`` minus its true projection, each
    disc's eccentricity (from the view's true DLT) removed."""
    from dltlab import scene_file
    from dltlab.core.frames import comparator_to_pixel
    from dltlab.core.targets import eccentricity
    cfg = json.loads((ds / "dataset.json").read_text())
    sc = scene_file.validate(cfg["scene"], "bench")
    normals = dict(zip(sc.ids, sc.target_normals()))
    out = []
    for truth_path in sorted((ds / "views").glob("[0-9]" * 6 + ".json")):
        t = json.loads(truth_path.read_text())
        det = json.loads(truth_path.with_suffix(".det.json").read_text())["detections"]
        true_uv = {g["id"]: (g["u"], g["v"]) for g in t["targets"]}
        pos = {g["id"]: (g["X"], g["Y"], g["Z"]) for g in t["targets"]}
        ids = [d["id"] for d in det]
        X = np.array([pos[i] for i in ids])
        ecc = eccentricity(np.array(t["dlt"]), X, np.array([normals[i] for i in ids]), sc.target_size / 2)
        w, h, pitch = sc.width_px, sc.height_px, t["pixel_pitch_mm"]
        ecc_px = comparator_to_pixel(ecc, w, h, pitch) - comparator_to_pixel(np.zeros_like(ecc), w, h, pitch)
        uv = np.array([[d["u"], d["v"]] for d in det]) - ecc_px
        out.append(uv - np.array([true_uv[i] for i in ids]))
    return np.concatenate(out)


def equal_accuracy(tmp, views):
    rows = {}
    for name, overrides in SETTINGS.items():
        out = tmp / f"eq-{len(rows)}"
        n = min(views, SLOW.get(name, views))
        seconds = run_dataset(scene_1280(overrides), n, out)
        res = detection_residuals(out)
        rows[name] = (60 * n / seconds, float(np.sqrt((res ** 2).sum(1).mean())),
                      float(np.linalg.norm(res.mean(0))), len(res))
    print(f"\nframes per minute at equal accuracy ({views} views each, 1280x800, whole processes):")
    print(f"{'setting':24s} {'frames/min':>10s} {'RMS px':>8s} {'|mean| px':>9s} {'detections':>10s}")
    for name, (fpm, rms, bias, n) in rows.items():
        print(f"{name:24s} {fpm:10.1f} {rms:8.4f} {bias:9.4f} {n:10d}")
    def fastest(names, rms_goal):
        ok = [(rows[n][0], n) for n in names if rows[n][1] <= rms_goal * (1 + EQUAL_RMS_TOLERANCE)]
        return max(ok) if ok else (None, None)

    old_fpm, old_rms = rows[OLD_DEFAULT][:2]
    default_fpm, default_rms = rows[DEFAULT][:2]
    print(f"default against {OLD_DEFAULT}: frames/min ratio {default_fpm / old_fpm:.3f}, "
          f"RMS ratio {default_rms / old_rms:.3f}")
    fpm, name = fastest(rows, old_rms)
    print(f"at {OLD_DEFAULT}'s RMS ({old_rms:.4f} px): the fastest setting is {name}, "
          f"frames/min ratio {fpm / old_fpm:.3f}")
    fixed = [n for n in rows if n.startswith("fixed")]
    fpm, name = fastest(fixed, default_rms)
    if name is None:
        print(f"at the default's RMS ({default_rms:.4f} px): no fixed sample count swept reaches it")
        print("equal_rms_fpm_ratio=nan")
    else:
        print(f"at the default's RMS ({default_rms:.4f} px): the fastest fixed sample count is {name}, "
              f"{rows[name][1]:.4f} px at {fpm:.1f} frames/min")
        print(f"equal_rms_fpm_ratio={default_fpm / fpm:.3f}")
    return rows


def docs_table(rows):
    """Part 3's table as docs/benchmarks/dataset.md shows it: frames per minute, RMS and
    |mean| per setting, the settings named as there."""
    from _docs import markdown_table

    def label(name):
        if name == OLD_DEFAULT:
            return f"{name} (the old default)"
        if name == DEFAULT:
            samples, threshold, least = name[name.index("(") + 1:-1].split("/")
            return f"**adaptive {samples}, {threshold}, min {least} (default)**"
        if name.startswith("adaptive "):
            samples, threshold, least = name.split()[1].split("/")
            return f"adaptive {samples}, {threshold}, min {least}"
        return name
    return markdown_table(["setting", "frames/min", "RMS px", "\\|mean\\| px"],
                          [[label(n), f"{fpm:.1f}", f"{rms:.4f}", f"{bias:.4f}"]
                           for n, (fpm, rms, bias, _) in rows.items()])


def resync(tmp, cfg):
    """Part 4, in this process (needs bpy)."""
    import bpy
    import cv2

    from dltlab import scene_file
    from dltlab.blender import build, render
    from dltlab.dataset.config import plan
    sc = scene_file.validate(cfg["scene"], "bench")
    bscene, cam = build.fresh_scene(sc)
    n = 6
    eops = [plan(sc, dict(cfg, views=n), v)[0] for v in range(n)]

    def stills(persistent, tag):
        bscene.render.use_persistent_data = persistent
        seconds = 0.0
        for v, eop in enumerate(eops):
            build.move_camera(cam, eop, sc)
            seconds += render.render_still(bscene, tmp / f"{tag}-{v}.png")
        return seconds / n

    def animation(tag):
        bscene.render.use_persistent_data = True
        for v, eop in enumerate(eops):
            build.move_camera(cam, eop, sc)
            for prop in ("location", "rotation_euler" if cam.rotation_mode != "QUATERNION" else "rotation_quaternion"):
                cam.keyframe_insert(prop, frame=v + 1)
            cam.data.keyframe_insert("clip_start", frame=v + 1)
            cam.data.keyframe_insert("clip_end", frame=v + 1)
        bscene.frame_start, bscene.frame_end = 1, n
        bscene.render.filepath = str(tmp / f"{tag}-####")
        with render.stdout_to_stderr():
            t = time.perf_counter()
            bpy.ops.render.render(animation=True)
            seconds = time.perf_counter() - t
        cam.animation_data_clear()
        cam.data.animation_data_clear()
        bscene.frame_set(1)
        return seconds / n

    times = {"stills, persistent data off": [], "stills, persistent data on": [], "animation, persistent data on": []}
    for r in range(ROUNDS):
        times["stills, persistent data off"].append(stills(False, f"off{r}"))
        times["stills, persistent data on"].append(stills(True, f"on{r}"))
        times["animation, persistent data on"].append(animation(f"anim{r}"))
    bscene.render.use_persistent_data = False

    def same(paths):
        return all(np.array_equal(cv2.imread(str(tmp / f"off0-{v}.png"), -1), cv2.imread(str(p), -1))
                   for v, p in enumerate(paths))
    identical = {"stills, persistent data off": True,
                 "stills, persistent data on": same([tmp / f"on0-{v}.png" for v in range(n)]),
                 "animation, persistent data on": same([tmp / f"anim0-{v + 1:04d}.png" for v in range(n)])}
    print(f"\nbetween views ({n} views, {ROUNDS} rounds interleaved, default sampling): render s per view")
    for name, ts in times.items():
        print(f"{name:31s} median {statistics.median(ts):.3f}  rounds {' '.join(f'{t:.3f}' for t in ts)}  "
              f"images identical to the worker's: {'yes' if identical[name] else 'no'}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, default=20)
    ap.add_argument("--memory-views", type=int, default=50)
    ap.add_argument("--equal-views", type=int, default=10)
    ap.add_argument("--parts", default="1234", help="which parts to run (part 1 prints the last line)")
    a = ap.parse_args(argv)
    if "1" not in a.parts:
        with tempfile.TemporaryDirectory() as tmp:
            if "4" in a.parts:
                run_dataset(scene_1280(), 1, Path(tmp) / "ds")
                (Path(tmp) / "resync").mkdir()
                resync(Path(tmp) / "resync", json.loads((Path(tmp) / "ds" / "dataset.json").read_text()))
            if "3" in a.parts:
                rows = equal_accuracy(Path(tmp), a.equal_views)
                write_docs_table(ap, a, rows)
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t_ds = run_dataset(scene_1280(), a.views, tmp / "ds")
        cfg = json.loads((tmp / "ds" / "dataset.json").read_text())
        (tmp / "cfg.json").write_text(json.dumps(cfg))
        (tmp / "plain").mkdir()
        (tmp / "plain.py").write_text(PLAIN)
        t = time.perf_counter()
        subprocess.run([sys.executable, str(tmp / "plain.py"), str(tmp / "cfg.json"), str(tmp / "plain")],
                       check=True, capture_output=True)
        t_plain = time.perf_counter() - t
        fpm_ds, fpm_plain = 60 * a.views / t_ds, 60 * a.views / t_plain
        print(f"shipped render default, {a.views} views 1280x800:")
        print(f"dltlab dataset: {t_ds:.1f} s = {fpm_ds:.1f} frames/min")
        print(f"plain bpy:      {t_plain:.1f} s = {fpm_plain:.1f} frames/min")

        from dltlab.dataset.config import plan, settings
        from dltlab.dataset.worker import render_views

        mem_cfg = dict(cfg, views=a.memory_views)
        (tmp / "mem" / "views").mkdir(parents=True)
        jobs = []
        sc = settings(tmp / "ds.scene.json", a.memory_views, cfg["poses"], cfg["seed"], 6, {})[0]
        for v in range(a.memory_views):
            eop, r = plan(sc, mem_cfg, v)
            jobs.append((v, eop.as_array().tolist(), r))
        rss = []
        render_views(mem_cfg, str(tmp / "mem"), jobs, 0,
                     on_done=lambda _: rss.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024))
        print(f"worker peak RSS: {rss[4]:.0f} MiB after 5 views, {rss[-1]:.0f} MiB after {len(rss)} views "
              f"(ratio {rss[-1] / rss[4]:.3f})")
        (tmp / "resync").mkdir()
        resync(tmp / "resync", cfg)
        rows = equal_accuracy(tmp, a.equal_views)
    print(f"\nthroughput_ratio={fpm_ds / fpm_plain:.3f}")
    write_docs_table(ap, a, rows)
    return 0


def write_docs_table(ap, a, rows):
    """Part 3's table into docs/benchmarks/dataset.md, when it ran with its documented
    --equal-views (the other parts do not change it)."""
    from _docs import documented_run, write_table  # benchmarks/ is the script's sys.path[0]
    if documented_run(ap, a, ignore=("views", "memory_views", "parts")):
        write_table("benchmarks/dataset", "dataset-equal-accuracy", docs_table(rows))


if __name__ == "__main__":
    sys.exit(main())
