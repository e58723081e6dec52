"""The closed loop: scene file -> camera placement -> targets -> render -> detection ->
DLT estimate -> decomposition and refinement -> comparison with Blender's camera -> report.

``run_check`` is what ``dltlab check`` and the add-on's Check operator call. Blender is
driven through the bpy module (``blender_*`` modules); everything else is pure.
Outputs go to a staging folder beside the target and are moved in when complete, with
report.json last, so a failed run leaves nothing that looks complete.
"""

import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import detect, report
from .core import Eop, decompose, estimate_dlt, refine
from .core.analysis import condition_numbers, normal_angles_deg
from .core.collinearity import project
from .core.dlt import dlt_from_orientation, dlt_project
from .core.targets import eccentricity
from .core.errors import InputError
from .core.frames import comparator_to_pixel, pixel_to_comparator

OUTPUTS = ("render.png", "overlay.png", "report.md", "report.json")


def _log(progress, msg):
    if progress:
        print(f"[dltlab check] {msg}", file=sys.stderr, flush=True)


def approximate_eop(sc):
    """The declared EOP perturbed by the scene's stated amount (never the exact truth):
    each angle by +-angle_deg, the centre by ``position`` along a random direction."""
    rng = np.random.default_rng(sc.approx_seed)
    signs = rng.choice([-1.0, 1.0], 3)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    e = sc.eop
    a = np.radians(sc.approx_angle_deg) * signs
    c = e.centre + sc.approx_position * d
    return Eop(*c.tolist(), e.omega_rad + a[0], e.phi_rad + a[1], e.kappa_rad + a[2])


def build_blender_scene(sc):
    """A fresh Blender scene (factory settings) with the scene file's camera, targets and
    render settings. Returns (bpy scene, camera object). The command line uses this;
    the add-on uses ``apply_scene`` on the user's own scene."""
    import bpy

    from . import blender_render

    with blender_render.stdout_to_stderr():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    return scene, apply_scene(sc, scene)


def apply_scene(sc, scene, cam=None):
    """Put a validated scene (``scene.Scene``) into a Blender scene: the camera (native, or
    the custom OSL camera where alpha != 0), the targets and the render settings. Returns
    the camera object (``cam``, or a new one made the scene's camera)."""
    import bpy

    from . import blender_camera, blender_render, blender_targets

    if cam is None:
        cam = blender_camera.new_camera(scene)
    scene.camera = cam
    custom = sc.needs_custom_camera()
    if custom and sc.engine != "CYCLES":
        raise InputError(f"{sc.name}: alpha != 0 needs the custom OSL camera, which only Cycles renders")
    blender_camera.place(cam, scene, sc.iop, sc.eop, sc.width_px, sc.height_px, sc.pitch_mm, sc.origin, custom)
    bpy.context.view_layer.update()
    blender_targets.build(scene, sc, sc.eop.R_image_to_ground[:, 1])
    blender_camera.clip_to(cam, sc.points - sc.origin)
    blender_render.configure(scene, sc.engine, sc.samples, sc.seed, sc.threads)
    bpy.context.view_layer.update()
    return cam


def detect_targets(sc, img):
    """Detections in pixels. Discs are matched by prediction from the *approximate* EOP."""
    if sc.target_kind == "aruco":
        return detect.detect_aruco(img, sc.dictionary, sc.ids)
    # discs: correspondence by prediction from an approximate camera
    approx = approximate_eop(sc)
    proj = project(sc.points, sc.iop, approx)
    pred = np.full((len(sc.points), 2), -1e6)
    ok = proj.in_front
    pred[ok] = comparator_to_pixel(proj.xy[ok], sc.width_px, sc.height_px, sc.pitch_mm)
    index = {pid: k for k, pid in enumerate(sc.ids)}

    def second_pass(det):
        try:
            L = estimate_dlt(sc.points[[index[i] for i in det.ids]], det.uv).L
        except InputError:
            return None
        return dlt_project(L, sc.points)

    return detect.detect_discs(img, sc.ids, pred, refine=second_pass)


def analyse(sc, ids, uv, truth_iop, truth_eop, correct_eccentricity=True):
    """Estimate, decompose and refine from pixel observations; compare with the truth."""
    index = {pid: k for k, pid in enumerate(sc.ids)}
    X = sc.points[[index[i] for i in ids]]
    xy = pixel_to_comparator(uv, sc.width_px, sc.height_px, sc.pitch_mm)
    est = estimate_dlt(X, xy, method="normalized", ids=ids)
    ecc_px = np.zeros((len(ids), 2))
    if sc.target_kind == "disc" and correct_eccentricity:
        # a disc's centroid is its ellipse's centre, not the image of its centre: correct
        # with the estimated DLT and the declared target geometry, then re-estimate
        normals = np.array([sc.point_normals[index[i]] if sc.point_normals[index[i]] is not None else
                            (sc.eop.centre - X[k] if isinstance(sc.target_normal, str) else sc.target_normal)
                            for k, i in enumerate(ids)])
        xy_raw = xy
        for _ in range(2):
            ecc = eccentricity(est.L, X, normals, sc.target_size / 2)
            xy = xy_raw - ecc
            est = estimate_dlt(X, xy, method="normalized", ids=ids)
        ecc_px = ecc / sc.pitch_mm * [1, -1]
        uv = uv - ecc_px
    methods = {m: decompose(est.L, m, XYZ=X) for m in ("closed_form", "factorization", "rq")}
    start = methods["closed_form"]
    ref = refine(X, xy, start.iop(), start.eop())
    truth = report.camera_values(truth_iop, truth_eop)
    declared = report.camera_values(sc.iop, sc.eop)
    recovered = report.camera_values(ref.iop, ref.eop)
    rows = report.compare(truth, declared, recovered, report.std_values(ref.std), sc.sigma_factor)
    uv_true = comparator_to_pixel(project(X, truth_iop, truth_eop).xy, sc.width_px, sc.height_px, sc.pitch_mm)
    res = uv - uv_true
    cn = condition_numbers(est.L)
    return {
        "parameters": rows,
        "methods": {m: {"iop": report.camera_values(d.iop(), d.eop())} for m, d in methods.items()},
        "dlt": {"L": est.L.tolist(), "method": est.method, "sigma0_px": est.sigma0 / sc.pitch_mm,
                "condition_number": est.condition_number, "warnings": est.warnings},
        "refinement": {"sigma0_px": ref.sigma0 / sc.pitch_mm, "free": list(ref.free)},
        "conditioning": {"normal_angles_deg": {k: float(v) for k, v in normal_angles_deg(est.L).items()},
                         "cond_D": float(cn["cond_D"]), "cond_D_unit_rows": float(cn["cond_D_unit_rows"])},
        "residuals": [{"id": i, "du_px": float(r[0]), "dv_px": float(r[1])} for i, r in zip(ids, res)],
        "detection_rms_px": float(np.sqrt((res ** 2).sum(1).mean())),
        "eccentricity_correction_max_px": float(np.linalg.norm(ecc_px, axis=1).max()),
        "detection_rms_uncorrected_px": float(np.sqrt(((res + ecc_px) ** 2).sum(1).mean())),
        "detection_max_px": float(np.linalg.norm(res, axis=1).max()),
        "uv_true": uv_true,
    }


def run_check(scene_file=None, out_dir="out", noise_free=False, progress=True, scene_obj=None,
              engine=None, samples=None):
    """Run the whole loop in a fresh Blender scene; returns the report dict
    (``report["pass"]``). Raises InputError for bad input."""
    from . import scene as scene_mod

    t0 = time.perf_counter()
    if scene_obj is None:
        scene_obj = scene_mod.load(scene_file) if scene_file else scene_mod.validate(
            scene_mod.seed_scene_dict("exp1"), "built-in scene seed-exp1")
    sc = scene_obj
    if engine or samples:
        data = dict(sc.raw, render={**sc.raw["render"], **({"engine": engine} if engine else {}),
                                    **({"samples": samples} if samples else {})})
        sc = scene_mod.validate(data, sc.name)
    _log(progress, f"scene {sc.name}: {len(sc.points)} {sc.target_kind} targets, "
                   f"{sc.width_px}x{sc.height_px} px, {sc.engine} {sc.samples} samples")
    _log(progress, "building the Blender scene (camera, targets, render settings)")
    bscene, cam = build_blender_scene(sc)
    steps = check_steps(sc, bscene, cam, out_dir, noise_free=noise_free, scene_file=scene_file, t0=t0)
    while True:
        try:
            msg = next(steps)
        except StopIteration as done:
            return done.value
        _log(progress, msg)


def check_steps(sc, bscene, cam, out_dir, noise_free=False, scene_file=None, t0=None):
    """The loop on a Blender scene that already holds ``sc``'s camera and targets, as a
    generator: it yields a progress message before each stage and returns the report
    (StopIteration.value). Closing it early (Esc in the add-on) removes the staging folder,
    so a cancelled run leaves nothing behind."""
    from . import blender_camera, blender_render

    t0 = time.perf_counter() if t0 is None else t0
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".dltlab-partial-", dir=out_dir))
    try:
        yield "reading back Blender's camera"
        truth_iop, truth_eop, model = blender_camera.read_camera(cam, bscene, sc.pitch_mm, sc.origin)
        t_render = 0.0
        if noise_free:
            yield "noise-free: true projections of Blender's camera instead of a render"
            uv_all = comparator_to_pixel(project(sc.points, truth_iop, truth_eop).xy,
                                         sc.width_px, sc.height_px, sc.pitch_mm)
            det = detect.Detections(list(sc.ids), uv_all)
            img = None
        else:
            yield "rendering"
            t_render = blender_render.render_still(bscene, staging / "render.png")
            yield f"rendered in {t_render:.2f} s; detecting targets"
            img = detect.read_image(staging / "render.png")
            det = detect_targets(sc, img)
        yield f"detected {len(det.ids)} of {len(sc.ids)}; estimating the DLT, decomposing, refining"
        if len(det.ids) < 6:
            raise InputError(f"{sc.name}: only {len(det.ids)} targets detected (missing {det.missing}, "
                             f"duplicated {det.duplicated}, ambiguous {det.ambiguous}); the DLT needs 6")
        a = analyse(sc, det.ids, det.uv, truth_iop, truth_eop, correct_eccentricity=not noise_free)
        failures = [f"{k}: |error| {abs(r['error']):.3g} > {sc.sigma_factor} x sigma {r['sigma']:.3g}"
                    for k, r in a["parameters"].items() if not r["pass"]]
        if not noise_free and a["detection_rms_px"] > sc.detection_rms_px:
            failures.append(f"detection RMS {a['detection_rms_px']:.4f} px > {sc.detection_rms_px} px")
        rep = {
            "scene": sc.name, "scene_file": str(scene_file) if scene_file else None,
            "pass": not failures, "failures": failures, "camera_model": model,
            "observations": "true projections (noise-free)" if noise_free else "detections",
            "render": {"engine": sc.engine, "samples": sc.samples, "seed": sc.seed},
            "targets": {"declared": len(sc.ids), "detected": len(det.ids), "used": len(det.ids),
                        "missing": det.missing, "duplicated": det.duplicated, "ambiguous": det.ambiguous,
                        "notes": det.notes},
            "tolerances": {"sigma_factor": sc.sigma_factor, "detection_rms_px": sc.detection_rms_px},
            "approximate_orientation": {"angle_deg": sc.approx_angle_deg, "position": sc.approx_position,
                                        "seed": sc.approx_seed},
            "origin": sc.origin.tolist(),
            "truth_dlt": dlt_from_orientation(truth_iop, truth_eop).tolist(),
            **{k: v for k, v in a.items() if k != "uv_true"},
        }
        names = ["report.md", "report.json"]
        if img is not None:
            yield "writing the overlay and the report"
            rep["overlay_factor"] = report.overlay(img, det.ids, det.uv, a["uv_true"], staging / "overlay.png")
            names = ["render.png", "overlay.png"] + names
        total = time.perf_counter() - t0
        rep["timing_s"] = {"total": total, "render": t_render, "outside_render": total - t_render}
        (staging / "report.md").write_text(report.markdown(rep))
        report.write_json(rep, staging / "report.json")
        report.publish(staging, out_dir, names)
        return rep
    finally:
        shutil.rmtree(staging, ignore_errors=True)
