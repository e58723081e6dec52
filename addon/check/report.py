"""The check's report: its dict (this module owns its keys), the pass rule, report.md.

Parameter names and units are ``vocabulary``'s: xp_mm, yp_mm, cx_mm, cy_mm (comparator
mm), alpha_rad, X0, Y0, Z0 (ground units), omega_deg, phi_deg, kappa_deg. ``truth`` is read
back from the camera Blender rendered; ``declared`` is the scene file's; ``recovered`` the
collinearity refinement from the detections, with its predicted standard deviation
``sigma``. A check passes when every |error| <= sigma_factor x sigma and (for rendered
observations) the detection RMS is within the scene's tolerance.
"""

import math
import time

from .. import sensor
from ..core.dlt import dlt_from_orientation
from ..core.rotation import wrap_angle
from . import projection

# ``analysis.analyse``'s entries that are objects for the caller (the figures, the rig), not report keys
ANALYSIS_OBJECTS = ("uv_true", "projection_map", "estimate", "refined")


def compare(truth, declared, recovered, sigma, sigma_factor):
    """Per-parameter rows, in ``truth``'s order (PARAMS, then k1..k3 for a distorted
    camera); angle errors are wrapped to (-180, 180] degrees."""
    rows = {}
    for k in truth:
        err = recovered[k] - truth[k]
        if k.endswith("_deg"):
            err = math.degrees(float(wrap_angle(math.radians(err))))
        s = sigma[k]
        ratio = err / s if s > 0 else (0.0 if err == 0 else math.inf)
        rows[k] = {"truth": truth[k], "declared": declared[k], "truth_minus_declared": truth[k] - declared[k],
                   "recovered": recovered[k], "error": err, "sigma": s, "error_over_sigma": ratio,
                   "pass": bool(abs(err) <= sigma_factor * s) if s > 0 else bool(err == 0)}
    return rows


def failures(sc, analysis, noise_free):
    """The pass rule: one line per failed condition (empty: the check passes). Beside the
    parameters and (for rendered observations) the detection RMS, the projection over the
    frame (``projection``: an honest sigma, and the camera right where it was observed;
    the noise-free loop is exact to rounding, where neither test means anything)."""
    out = [f"{k}: |error| {abs(r['error']):.3g} > {sc.sigma_factor} x sigma {r['sigma']:.3g}"
           for k, r in analysis["parameters"].items() if not r["pass"]]
    if not noise_free and analysis["detection_rms_px"] > sc.detection_rms_px:
        out.append(f"detection RMS {analysis['detection_rms_px']:.4f} px > {sc.detection_rms_px} px")
    if not noise_free and "projection_map" in analysis:
        out += projection.failures(analysis["projection_map"], analysis["detection_rms_px"])
    return out


def build(sc, scene_path, model, det, analysis, truth_iop, truth_eop, noise_free, failed_because=None,
          failure=None):
    """The report dict, without ``timing_s`` and ``overlay_factor`` (added by the loop).
    ``analysis`` is None when the check failed before it (``failed_because`` says why): the
    report then holds the targets and the reason, and no parameters. ``failure`` ({stage,
    error, message}) is a stage that raised (``stages``); the traceback is in failure.txt."""
    fails = [failed_because] if analysis is None else failures(sc, analysis, noise_free)
    analysis = {"parameters": {}} if analysis is None else analysis
    return {
        "scene": sc.name, "scene_file": str(scene_path) if scene_path else None,
        "pass": not fails, "failures": fails, "camera_model": model,
        "observations": "true projections (noise-free)" if noise_free else "detections",
        "render": render_settings(sc),
        "targets": {"declared": len(sc.ids), "detected": len(det.ids), "used": len(det.ids),
                    "missing": det.missing, "duplicated": det.duplicated, "ambiguous": det.ambiguous,
                    # every declared target not used, with its reason: ``status`` says whether it was
                    # excluded (seen or not, left out) or is missing, ambiguous or duplicated
                    "excluded": [{"id": i, "status": status, "reason": why}
                                 for i, (status, why) in det.unused().items()],
                    "notes": det.notes},
        "tolerances": {"sigma_factor": sc.sigma_factor, "detection_rms_px": sc.detection_rms_px},
        "approximate_orientation": {"angle_deg": sc.approx_angle_deg, "position": sc.approx_position,
                                    "focal_fraction": sc.approx_focal_fraction, "seed": sc.approx_seed},
        "origin": sc.origin.tolist(),
        "truth_dlt": dlt_from_orientation(truth_iop, truth_eop).tolist(),
        # the sensor's noise is on the render only: the noise-free loop observes no image
        **({"sensor": sensor.record(sc.sensor, view=0)} if sc.sensor is not None and not noise_free else {}),
        **({"failure": failure} if failure else {}),
        **{k: v for k, v in analysis.items() if k not in ANALYSIS_OBJECTS},
    }


def timing(t0, marks, render_s):
    """The report's ``timing_s``: the total from ``t0`` (perf_counter) to now, the render
    calls' seconds, the rest, and ``stages``: the seconds of each stage, from ``marks``
    {stage: perf_counter when it ended} in order ("scene": building the Blender scene and
    reading its camera back; "render": the render calls and the PNG write; "report": the
    figures, the overlay and the report, up to now)."""
    now = time.perf_counter()
    stages, last = {}, t0
    for name, t in marks.items():
        stages[name], last = t - last, t
    stages["report"] = now - last
    return {"total": now - t0, "render": render_s, "outside_render": now - t0 - render_s, "stages": stages}


def stages_text(t) -> str:
    """'scene 0.10 s, render 0.30 s, ...': the seconds of each stage (``timing``)."""
    st = (t or {}).get("stages")
    return ", ".join(f"{k} {v:.2f} s" for k, v in st.items()) if st else "not recorded"


def render_settings(sc):
    """The report's ``render`` block: the settings the render used."""
    return {"engine": sc.engine, "samples": sc.samples, "seed": sc.seed,
            "adaptive_threshold": sc.adaptive_threshold, "min_samples": sc.min_samples}


def render_path_text(p) -> str:
    """The render path in a line: regions (their count and share, the coarse pass) or the whole frame."""
    if not p:
        return "not recorded"
    if p["path"] != "regions":
        return p["path"] + (f" ({p['why']})" if p.get("why") else "")
    return (f"{p['regions']['count']} regions, {100 * p['regions']['share']:.2g} % of the frame, after a "
            f"{p['coarse_pass']['percent']} % coarse pass of {p['coarse_pass']['samples']} samples "
            f"({p['coarse_pass']['seconds']:.2f} s; {p['coarse_pass']['escaped_pixels']} pixels bright outside)")


def sensor_text(s) -> str:
    """The sensor's line in report.md (``sensor.record``)."""
    return (f"Sensor: full well {s['full_well_e']:g} e-, read noise {s['read_noise_e']:g} e-, {s['bit_depth']} bits "
            f"({s['electrons_per_dn']:.4g} e- per DN; stored as {s['storage']}), seed {s['seed']}, the noise of "
            f"view {s['view']}; render.png is the sensor's image.")


def render_text(r):
    """'16 samples', or 'adaptive sampling, 4-64 samples, threshold 0.01' (Cycles only)."""
    if r.get("adaptive_threshold", 0) > 0 and r["engine"] == "CYCLES":
        low = r.get("min_samples") or "auto"
        return f"adaptive sampling, {low}-{r['samples']} samples, threshold {r['adaptive_threshold']:g}"
    return f"{r['samples']} samples"


def markdown(rep):
    lines = [f"# dltlab check: {rep['scene']}", "",
             "**PASS**" if rep["pass"] else f"**FAIL**: {'; '.join(rep['failures'])}", "",
             f"Camera model in Blender: {rep['camera_model']}; engine {rep['render']['engine']}, "
             f"{render_text(rep['render'])}; rendered: {render_path_text(rep.get('render_path'))}; "
             f"observations: {rep['observations']}.", "",
             *([sensor_text(rep["sensor"]), ""] if "sensor" in rep else []),
             f"Targets: declared {rep['targets']['declared']}, detected {rep['targets']['detected']}, "
             f"used {rep['targets']['used']}; missing {rep['targets']['missing']}, duplicated "
             f"{rep['targets']['duplicated']}, ambiguous {rep['targets']['ambiguous']}.", "",
             "Not used: " + ("; ".join(f"{e['id']} ({e['status']}: {e['reason']})"
                                       for e in rep["targets"]["excluded"]) or "none") + ".", ""]
    if "dlt" not in rep:           # failed before the estimate: nothing more to show
        if "failure" in rep:
            f = rep["failure"]
            lines += [f"Failed stage: {f['stage']}: {f['error']}: {f['message']} (the traceback is in "
                      "failure.txt).", ""]
        lines += [f"Time: {rep['timing_s']['total']:.2f} s in all.", ""]
        return "\n".join(lines)
    lines += [f"Detection residuals against the true projection: RMS {rep['detection_rms_px']:.4f} px, "
              f"max {rep['detection_max_px']:.4f} px (tolerance {rep['tolerances']['detection_rms_px']} px).", "",
              f"Projection: {projection.text(rep['projection'])} (at depth {rep['projection']['depth']:.6g}; "
              f"{rep['projection']['within_3sigma_fraction']:.3f} of the grid within 3 sigma).", "",
              "| parameter | truth (Blender) | declared | recovered | error | sigma | error/sigma |",
              "|---|---|---|---|---|---|---|"]
    for k, r in rep["parameters"].items():
        lines.append(f"| {k} | {r['truth']:.9g} | {r['declared']:.9g} | {r['recovered']:.9g} | {r['error']:.3e} | "
                     f"{r['sigma']:.3e} | {r['error_over_sigma']:+.2f} |")
    c = rep["conditioning"]
    dlt, refined = rep["dlt"], rep["refinement"]
    lines += ["", f"DLT: sigma0 {dlt['sigma0_px']:.4f} px, condition number {dlt['condition_number']:.4g}; "
              f"plane-normal angles {c['normal_angles_deg']}; cond(D) {c['cond_D']:.4g}, "
              f"cond(D, unit rows) {c['cond_D_unit_rows']:.4g}.",
              f"Refinement: sigma0 {refined['sigma0_px']:.4f} px, free {', '.join(refined['free'])}.",
              f"Pass rule: every |error| <= {rep['tolerances']['sigma_factor']} sigma and detection RMS <= "
              f"{rep['tolerances']['detection_rms_px']} px.", "",
              f"Time: {rep['timing_s']['total']:.2f} s in all, render call {rep['timing_s']['render']:.2f} s, "
              f"outside the render {rep['timing_s']['outside_render']:.2f} s; by stage: "
              f"{stages_text(rep['timing_s'])}.", ""]
    return "\n".join(lines)
