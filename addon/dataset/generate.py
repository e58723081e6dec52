"""A dataset run from its settings to its manifest: ``dltlab dataset``.

Layout of DIR:
  dataset.json            the generator settings (written first; a folder holding other
                          settings is refused), and, once every view is present, the views'
                          coverage of the frame (``coverage``)
  coverage.png            observations per cell of the frame, the targets' images outlined
                          (``coverage.write_figure``), written when every view is present
  views/NNNNNN.png        the render (16-bit grey PNG; with the scene's camera.sensor its
                          image, 8-bit for an 8-bit sensor: ``sensor``), or NNNNNN.jpg with
                          --jpeg-quality (8-bit grey JPEG, ``worker.render_view``)
  views/NNNNNN.det.json   detections [{id, u, v}] (px, first pixel centre at 0)
  views/NNNNNN.json       ground truth (written last per view: its presence marks the view
                          complete): IOP/EOP in the seed's terms, the distortion (when the
                          camera has one), DLT L1..L11, OpenCV K, R, t (and distortion vector),
                          the Blender camera's own parameters, and every target's true
                          projection and visibility (in front and inside the frame)
  colmap/, opencv/, bop/  exports (``formats.colmap``, ``formats.opencv``, ``formats.bop``),
                          written when every view is present
  manifest.json           generator settings, versions, seed, SHA-256 of every file;
                          written last, when every view is present (``manifest``)

Determinism: poses depend only on (seed, view, attempt) (``poses``, planned by ``config``; calibration
poses on the seed and the view count, the whole plan at once: ``calibration_poses``), and with
--vary-iop each view's IOP and distortion only on (seed, view) (``intrinsics``); a view whose pose
sees fewer than ``min_visible`` targets is redrawn (attempt + 1) and the number of redraws
is recorded. The ground-truth JSON holds no timings, paths or checksums, so it is the same
byte for byte whatever the workers, shards or resumes. Files are written under temporary
names and renamed (``atomic``); a run killed at any moment resumes with ``--resume``.
Views are rendered by ``executors`` (worker processes or Dask), each view by ``worker``.
"""

import json
from pathlib import Path

from ..atomic import is_temporary, write_json
from ..errors import InputError
from ..scene_file import MIN_VISIBLE
from .config import parse_shard, plan, settings, view_intrinsics
from .executors import dataset_task, run_dask, run_local
from .intrinsics import to_job
from .manifest import finish
from .truth import image_suffix
from .worker import JSON_FORMAT, view_path


def complete_views(out, n, image=".png"):
    """The views of ``out`` whose truth, image (suffix ``image``: ``truth.image_suffix``) and
    detections are all present."""
    return {i for i in range(n) if all(view_path(out, i, s).exists() for s in (".json", image, ".det.json"))}


def generate(scene_path, views, out, kind="random", seed=0, workers=1, shard="0/1", resume=False,
             min_visible=MIN_VISIBLE, progress=True, scheduler=None, vary_iop=False, full_frame=False,
             jpeg_quality=None, cells=None, **pose_options):
    """Render a dataset (or this shard of it). Returns a summary dict. ``vary_iop``: each
    view its own IOP and distortion (``intrinsics``). ``jpeg_quality``: the views as
    ``NNNNNN.jpg`` of that quality (``worker.render_view``), a setting of the dataset.
    ``full_frame``: render whole frames, not the regions the targets cover (``worker``);
    the images are the same, so it is not a setting of the dataset and a resume may change it."""
    sc, cfg = settings(scene_path, views, kind, seed, min_visible, pose_options, vary_iop, jpeg_quality, cells)
    image = image_suffix(cfg.get("jpeg_quality"))
    si, sn = parse_shard(shard)
    if not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"--workers must be >= 1; got {workers}")
    # every pose of this shard planned before the folder is touched: a pose the limits
    # refuse is bad input, and nothing is written for it
    planned = {}
    for v in range(si, views, sn):
        view_iop = view_intrinsics(sc, cfg, v)
        planned[v] = (*plan(sc, cfg, v, view_iop), view_iop)
    out = Path(out)
    existing = out / "dataset.json"
    if existing.exists():
        try:
            old = json.loads(existing.read_text())
        except json.JSONDecodeError:
            raise InputError(f"{out}: dataset.json is unreadable; not a dltlab dataset folder") from None
        if {k: v for k, v in old.items() if k != "coverage"} != cfg:    # coverage: written when complete
            raise InputError(f"{out} holds another dataset (different scene or settings); choose an empty folder")
        if not resume and sn == 1 and complete_views(out, views, image):
            raise InputError(f"{out} already holds views of this dataset; add --resume to finish it")
    elif out.exists() and any(out.iterdir()):
        raise InputError(f"{out} is not empty and holds no dltlab dataset; choose an empty folder")
    (out / "views").mkdir(parents=True, exist_ok=True)
    if not existing.exists():
        write_json(existing, cfg, **JSON_FORMAT)
    for stale in (out / "views").iterdir():
        if is_temporary(stale):
            stale.unlink()  # left by a killed run
    done = complete_views(out, views, image)
    todo = [v for v in range(views) if v % sn == si and v not in done]
    jobs = []
    redrawn = 0
    for v in todo:
        eop, r, view_iop = planned[v]
        redrawn += r
        jobs.append((v, eop.as_array().tolist(), r, to_job(view_iop)))
    if scheduler:
        run_dask(cfg, out, jobs, workers, progress, scheduler, full_frame)
    else:
        run_local(cfg, out, jobs, workers, progress, task=dataset_task(full_frame))
    present = complete_views(out, views, image)
    summary = {"views": views, "rendered": len(jobs), "present": len(present), "redrawn": redrawn,
               "complete": len(present) == views, "shard": f"{si}/{sn}"}
    if summary["complete"]:
        finish(out, cfg)
    return summary
