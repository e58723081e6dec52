"""Synthetic datasets with exact ground truth: ``dltlab dataset`` and ``dltlab dataset verify``.

Layout of DIR:
  dataset.json            the generator settings (written first; a folder holding other
                          settings is refused)
  views/NNNNNN.png        the render (16-bit grey PNG)
  views/NNNNNN.det.json   detections [{id, u, v}] (px, first pixel centre at 0)
  views/NNNNNN.json       ground truth (written last per view: its presence marks the view
                          complete): IOP/EOP in the seed's terms, DLT L1..L11, OpenCV K, R, t,
                          the Blender camera's own parameters, and every target's true
                          projection and visibility (in front and inside the frame)
  colmap/, opencv/        exports (``exports``), written when every view is present
  manifest.json           generator settings, versions, seed, SHA-256 of every file;
                          written last, when every view is present

Determinism: poses depend only on (seed, view, attempt) (``poses``); a view whose pose
sees fewer than ``min_visible`` targets is redrawn (attempt + 1) and the number of redraws
is recorded. The ground-truth JSON holds no timings, paths or checksums, so it is the same
byte for byte whatever the workers, shards or resumes. Files are written under temporary
names and renamed; a run killed at any moment resumes with ``--resume``.
"""

import hashlib
import json
import math
import multiprocessing as mp
import os
import platform
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import __version__, poses
from .core import Eop, project
from .core.dlt import dlt_from_orientation
from .core.errors import InputError
from .core.frames import comparator_to_pixel, opencv_camera

MAX_ATTEMPTS = 200


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _atomic_json(obj, path):
    tmp = Path(str(path) + ".part")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True, allow_nan=False) + "\n")
    os.replace(tmp, path)


def parse_shard(spec):
    try:
        i, n = (int(x) for x in spec.split("/"))
    except (ValueError, AttributeError):
        raise InputError(f"--shard must be I/N with integers, 0 <= I < N; got {spec!r}") from None
    if not (n >= 1 and 0 <= i < n):
        raise InputError(f"--shard must be I/N with 0 <= I < N; got {spec!r}")
    return i, n


def settings(scene_file, views, kind, seed, min_visible, pose_options):
    from . import scene as scene_mod

    if not (isinstance(views, int) and views > 0):
        raise InputError(f"--views must be a positive integer; got {views}")
    if kind not in poses.KINDS:
        raise InputError(f"--poses must be one of {poses.KINDS}; got {kind!r}")
    if min_visible < 6:
        raise InputError(f"--min-visible must be >= 6 (the DLT needs 6 points); got {min_visible}")
    for k, v in pose_options.items():
        if v is not None and (not math.isfinite(v) or v < 0):
            raise InputError(f"--{k.replace('_', '-')} must be a finite number >= 0; got {v}")
    sc = scene_mod.load(scene_file)
    return sc, {"scene": sc.raw, "views": views, "poses": kind, "seed": seed,
                "min_visible": min_visible, "pose_options": {k: v for k, v in pose_options.items() if v is not None}}


def plan(sc, cfg, view):
    """(Eop, redraws) for one view: the first pose that sees ``min_visible`` targets."""
    for attempt in range(MAX_ATTEMPTS):
        eop = poses.pose(cfg["poses"], sc, view, cfg["views"], cfg["seed"], attempt, **cfg["pose_options"])
        if _visible(sc, sc.iop, eop).sum() >= cfg["min_visible"]:
            return eop, attempt
        if cfg["poses"] != "random":
            break  # orbit and strip poses do not change with the attempt
    raise InputError(f"view {view}: no {cfg['poses']} pose in {attempt + 1} tries sees "
                     f"{cfg['min_visible']} targets; widen the ranges or lower --min-visible")


def _visible(sc, iop, eop):
    proj = project(sc.points, iop, eop)
    ok = proj.in_front.copy()
    uv = np.full((len(sc.points), 2), np.nan)
    uv[ok] = comparator_to_pixel(proj.xy[ok], sc.width_px, sc.height_px, sc.pitch_mm)
    inside = ok & (uv[:, 0] >= -0.5) & (uv[:, 0] <= sc.width_px - 0.5) & (uv[:, 1] >= -0.5) & \
        (uv[:, 1] <= sc.height_px - 0.5)
    return inside


def view_truth(sc, view, redraws, iop, eop, blender_params):
    """The ground-truth dict of one view (``iop``, ``eop``: read back from Blender)."""
    from .report import camera_values

    proj = project(sc.points, iop, eop)
    vis = _visible(sc, iop, eop)
    uv = np.full((len(sc.points), 2), np.nan)
    uv[proj.in_front] = comparator_to_pixel(proj.xy[proj.in_front], sc.width_px, sc.height_px, sc.pitch_mm)
    K, R, t = opencv_camera(iop, eop, sc.width_px, sc.height_px, sc.pitch_mm)
    cv = camera_values(iop, eop)
    return {
        "view": view, "image": f"{view:06d}.png", "redraws": redraws, "pixel_pitch_mm": sc.pitch_mm,
        "iop": {"xp_mm": cv["xp_mm"], "yp_mm": cv["yp_mm"], "cx_mm": cv["cx_mm"], "cy_mm": cv["cy_mm"],
                "alpha": cv["alpha_rad"]},
        "eop": {k: cv[k] for k in ("X0", "Y0", "Z0", "omega_deg", "phi_deg", "kappa_deg")},
        "dlt": dlt_from_orientation(iop, eop).tolist(),
        "opencv": {"K": K.tolist(), "R": R.tolist(), "t": t.tolist(), "width": sc.width_px,
                   "height": sc.height_px, "pixel_centre": "first pixel centre at (0, 0), v down"},
        "blender": blender_params,
        "targets": [{"id": int(i), "X": float(P[0]), "Y": float(P[1]), "Z": float(P[2]),
                     "u": float(uv[k, 0]) if proj.in_front[k] else None,
                     "v": float(uv[k, 1]) if proj.in_front[k] else None, "visible": bool(vis[k])}
                    for k, (i, P) in enumerate(zip(sc.ids, sc.points))],
    }


def _blender_params(cam, scene):
    c = cam.data
    r = scene.render
    out = {"type": c.type, "lens_mm": c.lens, "sensor_fit": c.sensor_fit, "sensor_width_mm": c.sensor_width,
           "sensor_height_mm": c.sensor_height, "shift_x": c.shift_x, "shift_y": c.shift_y,
           "pixel_aspect_x": r.pixel_aspect_x, "pixel_aspect_y": r.pixel_aspect_y,
           "resolution": [r.resolution_x, r.resolution_y], "rotation_mode": cam.rotation_mode,
           "rotation_euler_rad": list(cam.rotation_euler), "location_local": list(cam.location)}
    if c.type == "CUSTOM":
        out["custom_shader_params"] = {k: float(c.cycles_custom[k]) for k in ("fx", "fy", "skew", "u0", "v0")}
    return json.loads(json.dumps(out))


def _worker(cfg, out, jobs, threads, queue):
    """One process: its own bpy, the scene built once, then one render per job."""
    from . import blender_camera, blender_render, detect, pipeline, scene as scene_mod

    sc = scene_mod.validate(cfg["scene"], "dataset scene")
    sc = replace(sc, threads=threads)
    bscene, cam = pipeline.build_blender_scene(sc)
    views = Path(out) / "views"
    for view, eop_values, redraws in jobs:
        eop = Eop(*eop_values)
        blender_camera.set_pose(cam, eop, sc.origin)
        import bpy

        bpy.context.view_layer.update()
        blender_camera.clip_to(cam, sc.points - sc.origin)
        tmp_png = views / f".{view:06d}.render.png"
        blender_render.render_still(bscene, tmp_png)
        iop_b, eop_b, _ = blender_camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
        img = detect.read_image(tmp_png)
        det = pipeline.detect_targets(replace(sc, eop=eop), img)
        truth = view_truth(sc, view, redraws, iop_b, eop_b, _blender_params(cam, bscene))
        os.replace(tmp_png, views / f"{view:06d}.png")
        _atomic_json({"view": view, "detections": [{"id": int(i), "u": float(u), "v": float(v)}
                                                   for i, (u, v) in zip(det.ids, det.uv)],
                      "missing": det.missing, "duplicated": det.duplicated, "ambiguous": det.ambiguous},
                     views / f"{view:06d}.det.json")
        _atomic_json(truth, views / f"{view:06d}.json")       # last: the view is complete
        if queue is not None:
            queue.put(view)


def complete_views(out, n):
    v = Path(out) / "views"
    return {i for i in range(n) if (v / f"{i:06d}.json").exists() and (v / f"{i:06d}.png").exists()
            and (v / f"{i:06d}.det.json").exists()}


def generate(scene_file, views, out, kind="random", seed=0, workers=1, shard="0/1", resume=False,
             min_visible=6, progress=True, scheduler=None, **pose_options):
    """Render a dataset (or this shard of it). Returns a summary dict."""
    sc, cfg = settings(scene_file, views, kind, seed, min_visible, pose_options)
    si, sn = parse_shard(shard)
    if not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"--workers must be >= 1; got {workers}")
    out = Path(out)
    existing = out / "dataset.json"
    if existing.exists():
        try:
            old = json.loads(existing.read_text())
        except json.JSONDecodeError:
            raise InputError(f"{out}: dataset.json is unreadable; not a dltlab dataset folder") from None
        if old != cfg:
            raise InputError(f"{out} holds another dataset (different scene or settings); choose an empty folder")
        if not resume and sn == 1 and complete_views(out, views):
            raise InputError(f"{out} already holds views of this dataset; add --resume to finish it")
    elif out.exists() and any(out.iterdir()):
        raise InputError(f"{out} is not empty and holds no dltlab dataset; choose an empty folder")
    (out / "views").mkdir(parents=True, exist_ok=True)
    if not existing.exists():
        _atomic_json(cfg, existing)
    for stale in (out / "views").glob(".*"):
        stale.unlink()  # temporaries of a killed run
    done = complete_views(out, views)
    todo = [v for v in range(views) if v % sn == si and v not in done]
    jobs = []
    redrawn = 0
    for v in todo:
        eop, r = plan(sc, cfg, v)
        redrawn += r
        jobs.append((v, eop.as_array().tolist(), r))
    if scheduler:
        _run_jobs_dask(cfg, out, jobs, workers, progress, scheduler)
    else:
        _run_jobs(cfg, out, jobs, workers, progress)
    present = complete_views(out, views)
    summary = {"views": views, "rendered": len(jobs), "present": len(present), "redrawn": redrawn,
               "complete": len(present) == views, "shard": f"{si}/{sn}"}
    if summary["complete"]:
        finish(out, cfg)
    return summary


def _run_jobs(cfg, out, jobs, workers, progress):
    if not jobs:
        return
    from tqdm import tqdm

    workers = min(workers, len(jobs))
    threads = max(1, (os.cpu_count() or 1) // workers)
    bar = tqdm(total=len(jobs), unit="view", disable=not progress, desc="rendering")
    try:
        if workers == 1:
            class _Q:
                def put(self, _):
                    bar.update(1)
            _worker(cfg, str(out), jobs, threads, _Q())
            return
        ctx = mp.get_context("spawn")
        queue = ctx.Queue()
        procs = [ctx.Process(target=_worker, args=(cfg, str(out), jobs[k::workers], threads, queue))
                 for k in range(workers)]
        for p in procs:
            p.start()
        got = 0
        while got < len(jobs):
            try:
                queue.get(timeout=1.0)
                got += 1
                bar.update(1)
            except Exception:  # noqa: BLE001 - queue.Empty; check the workers are alive
                if all(not p.is_alive() for p in procs):
                    break
        for p in procs:
            p.join()
        bad = [p.exitcode for p in procs if p.exitcode != 0]
        if bad:
            raise InputError(f"{len(bad)} worker(s) failed (exit codes {bad}); rerun with --resume")
    finally:
        bar.close()


def _dask_task(cfg, out, jobs, threads):
    _worker(cfg, out, jobs, threads, None)
    return [j[0] for j in jobs]


def _run_jobs_dask(cfg, out, jobs, workers, progress, scheduler):
    """The same jobs on a Dask distributed cluster: ``scheduler`` is an address
    (tcp://host:port, workers sharing DIR's file system) or "local" for a LocalCluster of
    ``workers`` single-threaded worker processes. One task per worker's slice of views, so
    each worker builds its Blender scene once."""
    if not jobs:
        return
    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout=10)
    except OSError as exc:
        raise InputError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from None
    try:
        n = max(1, min(len(jobs), len(client.scheduler_info()["workers"]) or workers))
        threads = max(1, (os.cpu_count() or 1) // n) if scheduler == "local" else 0
        futures = [client.submit(_dask_task, cfg, str(out), jobs[k::n], threads, pure=False) for k in range(n)]
        with tqdm(total=len(jobs), unit="view", disable=not progress, desc="rendering (dask)") as bar:
            for fut in as_completed(futures):
                bar.update(len(fut.result()))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def finish(out, cfg):
    """Exports and the manifest (last), once every view is present."""
    from . import exports

    out = Path(out)
    views = [json.loads((out / "views" / f"{v:06d}.json").read_text()) for v in range(cfg["views"])]
    exports.write_colmap(views, out / "colmap")
    (out / "opencv").mkdir(exist_ok=True)
    for v in views:
        exports.write_opencv_yaml(v, out / "opencv" / f"{v['view']:06d}.yml")
    files = sorted(p for p in out.rglob("*") if p.is_file() and p.name != "manifest.json"
                   and not p.name.startswith(".") and not p.name.endswith(".part"))
    import bpy
    import cv2

    manifest = {
        "generator": "dltlab dataset", "settings": {k: v for k, v in cfg.items() if k != "scene"},
        "scene_name": cfg["scene"]["name"], "seed": cfg["seed"], "views": cfg["views"],
        "redrawn": sum(v["redraws"] for v in views),
        "versions": {"dltlab": __version__, "bpy": bpy.app.version_string, "opencv": cv2.__version__,
                     "numpy": np.__version__, "python": platform.python_version()},
        "files": {str(p.relative_to(out)): _sha256(p) for p in files},
    }
    _atomic_json(manifest, out / "manifest.json")
    return manifest


def verify(out):
    """Re-check a dataset: checksums, missing views, and the stored ground truth against
    the stored projections. Returns (ok, problems)."""
    out = Path(out)
    problems = []
    mpath = out / "manifest.json"
    if not mpath.exists():
        return False, [f"{out}: no manifest.json (the dataset is incomplete or not a dltlab dataset)"]
    try:
        manifest = json.loads(mpath.read_text())
    except json.JSONDecodeError:
        return False, [f"{mpath}: not valid JSON"]
    for rel, digest in manifest["files"].items():
        p = out / rel
        if not p.exists():
            problems.append(f"missing: {rel}")
        elif _sha256(p) != digest:
            problems.append(f"corrupt (checksum): {rel}")
    for v in range(manifest["views"]):
        p = out / "views" / f"{v:06d}.json"
        if not p.exists():
            problems.append(f"missing view {v}")
            continue
        try:
            t = json.loads(p.read_text())
            problems.extend(_check_view(t))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            problems.append(f"view {v}: unreadable ground truth ({exc})")
    return not problems, problems


def _check_view(t):
    from .core import Iop

    i, e = t["iop"], t["eop"]
    iop = Iop(i["xp_mm"], i["yp_mm"], i["cx_mm"], i["cy_mm"], i["alpha"])
    eop = Eop.from_degrees(e["X0"], e["Y0"], e["Z0"], e["omega_deg"], e["phi_deg"], e["kappa_deg"])
    oc = t["opencv"]
    W, H = oc["width"], oc["height"]
    pitch = t["pixel_pitch_mm"]
    X = np.array([[g["X"], g["Y"], g["Z"]] for g in t["targets"]])
    stored = np.array([[np.nan if g["u"] is None else g["u"], np.nan if g["v"] is None else g["v"]]
                       for g in t["targets"]])
    proj = project(X, iop, eop)
    uv = np.full_like(stored, np.nan)
    uv[proj.in_front] = comparator_to_pixel(proj.xy[proj.in_front], W, H, pitch)
    h = (X @ np.array(oc["R"]).T + np.array(oc["t"])) @ np.array(oc["K"]).T
    uv_cv = h[:, :2] / h[:, 2:]
    ok = np.isfinite(stored[:, 0])
    bad = []
    if not np.array_equal(ok, proj.in_front):
        bad.append(f"view {t['view']}: stored visibility disagrees with the ground truth")
    elif ok.any():
        d1 = np.abs(uv[ok] - stored[ok]).max()
        d2 = np.abs(uv_cv[ok] - stored[ok]).max()
        if d1 > 1e-6 or d2 > 1e-6:
            bad.append(f"view {t['view']}: stored projections disagree with the ground truth "
                       f"by {max(d1, d2):.3g} px")
    return bad
