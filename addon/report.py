"""The check's report: parameters against Blender's ground truth, written as report.json,
report.md and overlay.png (pure: no bpy).

Parameter names and units: xp_mm, yp_mm, cx_mm, cy_mm (comparator mm), alpha_rad, X0, Y0,
Z0 (ground units), omega_deg, phi_deg, kappa_deg. ``truth`` is read back from the camera
Blender rendered; ``declared`` is the scene file's; ``recovered`` the collinearity
refinement from the detections, with its predicted standard deviation ``sigma``.
"""

import json
import math
import os
from pathlib import Path

import cv2
import numpy as np

from .core.rotation import wrap_angle

PARAMS = ("xp_mm", "yp_mm", "cx_mm", "cy_mm", "alpha_rad", "X0", "Y0", "Z0", "omega_deg", "phi_deg", "kappa_deg")


def camera_values(iop, eop):
    """{name: value} in the report's units for an (Iop, Eop) pair."""
    return {"xp_mm": iop.xp, "yp_mm": iop.yp, "cx_mm": iop.cx, "cy_mm": iop.cy, "alpha_rad": iop.alpha,
            "X0": eop.X0, "Y0": eop.Y0, "Z0": eop.Z0, "omega_deg": math.degrees(eop.omega_rad),
            "phi_deg": math.degrees(eop.phi_rad), "kappa_deg": math.degrees(eop.kappa_rad)}


def std_values(std):
    out = {"xp_mm": std["xp"], "yp_mm": std["yp"], "cx_mm": std["cx"], "cy_mm": std["cy"],
           "alpha_rad": std["alpha"], "X0": std["X0"], "Y0": std["Y0"], "Z0": std["Z0"]}
    for a in ("omega", "phi", "kappa"):
        out[f"{a}_deg"] = math.degrees(std[f"{a}_rad"])
    return out


def compare(truth, declared, recovered, sigma, sigma_factor):
    """Per-parameter rows; angle errors are wrapped to (-180, 180] degrees."""
    rows = {}
    for k in PARAMS:
        err = recovered[k] - truth[k]
        if k.endswith("_deg"):
            err = math.degrees(float(wrap_angle(math.radians(err))))
        s = sigma[k]
        ratio = err / s if s > 0 else (0.0 if err == 0 else math.inf)
        rows[k] = {"truth": truth[k], "declared": declared[k], "truth_minus_declared": truth[k] - declared[k],
                   "recovered": recovered[k], "error": err, "sigma": s, "error_over_sigma": ratio,
                   "pass": bool(abs(err) <= sigma_factor * s) if s > 0 else bool(err == 0)}
    return rows


def markdown(rep):
    lines = [f"# dltlab check: {rep['scene']}", "",
             f"**{'PASS' if rep['pass'] else 'FAIL'}**" + ("" if rep["pass"] else ": " + "; ".join(rep["failures"])), "",
             f"Camera model in Blender: {rep['camera_model']}; engine {rep['render']['engine']}, "
             f"{rep['render']['samples']} samples; observations: {rep['observations']}.", "",
             f"Targets: declared {rep['targets']['declared']}, detected {rep['targets']['detected']}, "
             f"used {rep['targets']['used']}; missing {rep['targets']['missing']}, duplicated "
             f"{rep['targets']['duplicated']}, ambiguous {rep['targets']['ambiguous']}.", "",
             f"Detection residuals against the true projection: RMS {rep['detection_rms_px']:.4f} px, "
             f"max {rep['detection_max_px']:.4f} px (tolerance {rep['tolerances']['detection_rms_px']} px).", "",
             "| parameter | truth (Blender) | declared | recovered | error | sigma | error/sigma |",
             "|---|---|---|---|---|---|---|"]
    for k, r in rep["parameters"].items():
        lines.append(f"| {k} | {r['truth']:.9g} | {r['declared']:.9g} | {r['recovered']:.9g} | {r['error']:.3e} | "
                     f"{r['sigma']:.3e} | {r['error_over_sigma']:+.2f} |")
    c = rep["conditioning"]
    lines += ["", f"DLT: sigma0 {rep['dlt']['sigma0_px']:.4f} px, condition number {rep['dlt']['condition_number']:.4g}; "
              f"plane-normal angles {c['normal_angles_deg']}; cond(D) {c['cond_D']:.4g}, "
              f"cond(D, unit rows) {c['cond_D_unit_rows']:.4g}.",
              f"Refinement: sigma0 {rep['refinement']['sigma0_px']:.4f} px, free {', '.join(rep['refinement']['free'])}.",
              f"Pass rule: every |error| <= {rep['tolerances']['sigma_factor']} sigma and detection RMS <= "
              f"{rep['tolerances']['detection_rms_px']} px.", "",
              f"Time: {rep['timing_s']['total']:.2f} s in all, render call {rep['timing_s']['render']:.2f} s, "
              f"outside the render {rep['timing_s']['outside_render']:.2f} s.", ""]
    return "\n".join(lines)


def overlay(img, ids, uv_detected, uv_true, path, max_arrow_px=40.0):
    """Detections (circles), ids and residual vectors (detected - true, magnified) on the render."""
    disp = np.clip(np.sqrt(np.clip(img, 0, 1)) * 255 * 0.6, 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(disp, cv2.COLOR_GRAY2BGR)
    H, W = img.shape
    res = np.asarray(uv_detected) - np.asarray(uv_true)
    biggest = float(np.linalg.norm(res, axis=1).max()) if len(res) else 0.0
    factor = 10 ** math.floor(math.log10(max_arrow_px / biggest)) if biggest > 0 else 1.0
    scale = max(1, round(max(H, W) / 1500))
    for pid, d, r in zip(ids, uv_detected, res):
        p = (int(round(d[0])), int(round(d[1])))
        cv2.circle(rgb, p, 6 * scale, (0, 255, 0), scale, cv2.LINE_AA)
        tip = (int(round(d[0] + factor * r[0])), int(round(d[1] + factor * r[1])))
        cv2.arrowedLine(rgb, p, tip, (0, 0, 255), scale, cv2.LINE_AA, tipLength=0.2)
        cv2.putText(rgb, str(pid), (p[0] + 8 * scale, p[1] - 8 * scale), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5 * scale, (255, 255, 0), scale, cv2.LINE_AA)
    cv2.putText(rgb, f"residual vectors (detected - true) x{factor:g}", (20 * scale, 40 * scale),
                cv2.FONT_HERSHEY_SIMPLEX, 0.8 * scale, (0, 0, 255), 2 * scale, cv2.LINE_AA)
    if not cv2.imwrite(str(path), rgb, [cv2.IMWRITE_PNG_COMPRESSION, 1]):  # fast: it is a preview
        raise OSError(f"cannot write {path}")
    return factor


def write_json(obj, path):
    Path(path).write_text(json.dumps(obj, indent=2, allow_nan=False) + "\n")


def publish(staging, out_dir, names):
    """Move finished files from ``staging`` into ``out_dir``, report.json last."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ordered = [n for n in names if n != "report.json"] + [n for n in names if n == "report.json"]
    for n in ordered:
        os.replace(Path(staging) / n, out_dir / n)
