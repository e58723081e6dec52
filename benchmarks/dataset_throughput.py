"""Dataset throughput and memory.

In one run:
  1. 20 views at 1280x800 (Cycles, 16 samples) through ``dltlab dataset`` (one worker),
     and the same 20 renders through a minimal plain bpy script with the same scene,
     poses and settings but no ground truth or detection; both as whole processes (bpy
     start-up included). Frames per minute for both, and their ratio.
  2. The peak RSS of one worker after 5 and after 50 views (the worker run in this
     process, its progress queue recording ru_maxrss).
The last line is ``throughput_ratio=<dataset fpm / plain fpm>``.

    python benchmarks/dataset_throughput.py [--views 20] [--memory-views 50]
"""

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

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


def scene_1280():
    d = json.loads((ROOT / "tests" / "data" / "small-discs.json").read_text())
    d["name"] = "bench-1280x800"
    d["camera"].update(width_px=1280, height_px=800, pixel_pitch_mm=0.02)
    return d


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--views", type=int, default=20)
    ap.add_argument("--memory-views", type=int, default=50)
    a = ap.parse_args(argv)
    dltlab = str(Path(sys.executable).with_name("dltlab"))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scene_file = tmp / "scene.json"
        scene_file.write_text(json.dumps(scene_1280()))
        t = time.perf_counter()
        subprocess.run([dltlab, "dataset", "--scene", str(scene_file), "--views", str(a.views),
                        "--out", str(tmp / "ds"), "--json"], check=True, capture_output=True)
        t_ds = time.perf_counter() - t
        cfg = json.loads((tmp / "ds" / "dataset.json").read_text())
        (tmp / "cfg.json").write_text(json.dumps(cfg))
        (tmp / "plain").mkdir()
        (tmp / "plain.py").write_text(PLAIN)
        t = time.perf_counter()
        subprocess.run([sys.executable, str(tmp / "plain.py"), str(tmp / "cfg.json"), str(tmp / "plain")],
                       check=True, capture_output=True)
        t_plain = time.perf_counter() - t
        fpm_ds, fpm_plain = 60 * a.views / t_ds, 60 * a.views / t_plain
        print(f"dltlab dataset: {a.views} views 1280x800 in {t_ds:.1f} s = {fpm_ds:.1f} frames/min")
        print(f"plain bpy:      {a.views} views 1280x800 in {t_plain:.1f} s = {fpm_plain:.1f} frames/min")

        from dltlab.dataset.config import plan, settings
        from dltlab.dataset.worker import render_views

        mem_cfg = dict(cfg, views=a.memory_views)
        (tmp / "mem" / "views").mkdir(parents=True)
        jobs = []
        sc = settings(scene_file, a.memory_views, cfg["poses"], cfg["seed"], 6, {})[0]
        for v in range(a.memory_views):
            eop, r = plan(sc, mem_cfg, v)
            jobs.append((v, eop.as_array().tolist(), r))
        rss = []
        render_views(mem_cfg, str(tmp / "mem"), jobs, 0,
                     on_done=lambda _: rss.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024))
        print(f"worker peak RSS: {rss[4]:.0f} MiB after 5 views, {rss[-1]:.0f} MiB after {len(rss)} views "
              f"(ratio {rss[-1] / rss[4]:.3f})")
    print(f"throughput_ratio={fpm_ds / fpm_plain:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
