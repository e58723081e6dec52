"""The core commands: ``tables``, ``forward``, ``estimate``, ``decompose`` (no Blender)."""

import sys
import warnings

import numpy as np

from .. import core
from ..core.dlt import NearDegenerateWarning
from ..core.slides import experiments
from ..errors import EXIT_FAIL, EXIT_OK
from .csv_input import read_csv
from .output import emit
from .serialise import (
    DIST_KEYS,
    all_methods,
    cli_distortion,
    decomposition_json,
    dist_json,
    eop_json,
    iop_json,
    std_json,
)
from .text import fmt, fmt_std, print_matrix, print_methods


def cmd_tables(args):
    checks = experiments.reproduce_tables()
    ana = experiments.seed_analysis(args.sigma_mm)
    ok = all(c.ok for c in checks)
    if args.json:
        emit({"pass": ok, "tables": [
            {"table": c.table, "experiment": c.experiment, "decimals": c.decimals, "note": c.note,
             "printed": None if c.printed is None else c.printed.tolist(),
             "computed": c.computed.tolist(), "max_abs_diff": c.max_abs_diff, "match": c.ok}
            for c in checks], "analysis": ana})
        return EXIT_OK if ok else EXIT_FAIL
    for c in checks:
        status = "printed: none (ours)" if c.printed is None else (
            f"max |diff| {c.max_abs_diff:.2e}  {'MATCH' if c.ok else 'MISMATCH'} at {c.decimals} decimals")
        print(f"\n== {c.table} [{c.experiment}]  {status}")
        if c.note:
            print(f"   {c.note}")
        comp = np.atleast_2d(c.computed)
        pr = None if c.printed is None else np.atleast_2d(c.printed)
        for i, row in enumerate(comp):
            line = "   computed " + " ".join(fmt(v, 15, c.decimals) for v in row)
            if pr is not None:
                line += "   | printed " + " ".join(fmt(v, 15, c.decimals) for v in pr[i])
            print(line)
    print("\n== Final analysis (slides 'Analysis'), per experiment")
    for e, a in ana.items():
        ang = a["normal_angles_deg"]
        print(f"  {e}: plane-normal angles n1n2 {ang['12']:.4f}  n1n3 {ang['13']:.4f}  "
              f"n2n3 {ang['23']:.4f} deg; cond(D) {a['condition']['cond_D']:.4f}, "
              f"cond(D, unit rows) {a['condition']['cond_D_unit_rows']:.6f}")
        print(f"        perspective-centre error from the printed 8-decimal DLT: "
              f"{a['rounding_pc_error_norm_m']:.3e} m")
        s = a["predicted_std"]
        print(f"        predicted std at {a['sigma_image_mm']} mm image noise: X0 {s['X0']:.4f} m, "
              f"Y0 {s['Y0']:.4f} m, Z0 {s['Z0']:.4f} m, xp {s['xp']:.4f} mm, cx {s['cx']:.4f} mm")
        top = a["strongest_correlations"][0]
        print(f"        strongest correlation: {top['a']}-{top['b']} {top['r']:+.4f}")
    a1, a2 = ana["exp1"], ana["exp2"]
    ratio = a2["predicted_std"]["X0"] / a1["predicted_std"]["X0"]
    print(f"  exp2 against exp1: smallest normal angle {min(a2['normal_angles_deg'].values()):.2f} vs "
          f"{min(a1['normal_angles_deg'].values()):.2f} deg, cond(D, unit rows) "
          f"{a2['condition']['cond_D_unit_rows']:.4f} vs {a1['condition']['cond_D_unit_rows']:.4f}, "
          f"rounding error of X0 x{a2['rounding_pc_error_norm_m'] / a1['rounding_pc_error_norm_m']:.2f}: "
          "the planes intersect worse.")
    print(f"  Under image noise the predicted std of X0 is x{ratio:.4f}: a principal-point shift only "
          "translates the image, so the least-squares precision does not change (docs/core.md, \"The slides' "
          "final analysis\").")
    print(f"\n{sum(c.ok for c in checks)} of {len(checks)} tables match"
          f" ({sum(c.printed is not None for c in checks)} printed)" + ("" if ok else "  FAIL"))
    return EXIT_OK if ok else EXIT_FAIL


def cmd_forward(args):
    iop = core.Iop(*args.iop)
    X0, Y0, Z0, w, p, k = args.eop
    eop = core.Eop.from_degrees(X0, Y0, Z0, w, p, k)
    L = core.dlt_from_orientation(iop, eop)
    dist = cli_distortion(args.dist)
    out = {"dlt": L.tolist(), "K": iop.K.tolist(), "R": eop.R_image_to_ground.tolist()}
    if dist is not None:
        out["dist"] = dist_json(dist)
    if args.points:
        ids, X = read_csv(args.points, ("id", "X", "Y", "Z"))
        proj = core.project(X, iop, eop, dist)
        out["points"] = [{"id": i, "x": float(xy[0]) if ok else None, "y": float(xy[1]) if ok else None,
                          "behind_camera": not bool(f), "beyond_fold": bool(b)}
                         for i, xy, f, b, ok in zip(ids, proj.xy, proj.in_front, proj.beyond_fold, proj.imaged)]
    if args.json:
        emit(out)
        return EXIT_OK
    print("DLT parameters (L12 = 1):")
    print_matrix("", core.dlt_matrix(L))
    if dist is not None:
        print("The DLT is the undistorted camera; the points below are distorted "
              f"(k1 k2 p1 p2 k3 = {' '.join(f'{v:g}' for v in dist.opencv())}).")
    for pt in out.get("points", []):
        if pt["behind_camera"]:
            print(f"  point {pt['id']}: behind the camera")
        elif pt["beyond_fold"]:
            print(f"  point {pt['id']}: beyond the lens's fold (the distortion turns back before its ray)")
        else:
            print(f"  point {pt['id']}: x {pt['x']:.8f}  y {pt['y']:.8f}")
    return EXIT_OK


def cmd_decompose(args):
    L = np.array(args.L, dtype=float)
    methods = all_methods(L, sign_rule=args.sign_rule)
    out = {"dlt": L.tolist(), "methods": {m: decomposition_json(d) for m, d in methods.items()}}
    if args.json:
        emit(out)
        return EXIT_OK
    print_methods(methods)
    return EXIT_OK


def cmd_estimate(args):
    ids, data = read_csv(args.file, ("id", "X", "Y", "Z", "x", "y"))
    XYZ, xy = data[:, :3], data[:, 3:]
    dist = cli_distortion(args.dist)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NearDegenerateWarning)
        est = core.estimate_dlt(XYZ, xy, method=args.method, ids=ids)
        if dist is not None:
            # The DLT is linear only in undistorted coordinates, and undistorting needs the
            # IOP: undistort with the first DLT's, then estimate again.
            iop1 = core.decompose(est.L, "closed_form", XYZ=XYZ).iop()
            est = core.estimate_dlt(XYZ, core.distortion.remove_distortion(xy, iop1, dist), method=args.method, ids=ids)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    methods = all_methods(est.L, XYZ=XYZ, sign_rule=args.sign_rule)
    free = tuple(n for n in args.free_iop.split(",") if n) if args.free_iop else ()
    start = methods["closed_form"]
    ref = core.refine(XYZ, xy, start.iop(), start.eop(), free_iop=free, ids=ids, dist=dist)
    out = {
        "dlt": est.L.tolist(), "dlt_method": est.method, "dlt_std": est.std.tolist(),
        "sigma0": est.sigma0, "condition_number": est.condition_number, "warnings": est.warnings,
        "residuals": [{"id": i, "x": float(r[0]), "y": float(r[1])} for i, r in zip(ids, est.residuals)],
        "methods": {m: decomposition_json(d) for m, d in methods.items()},
        "refined": {"iop": iop_json(ref.iop), "eop": eop_json(ref.eop), "std": std_json(ref.std),
                    **({"dist": dist_json(ref.dist), "dist_std": {k: ref.std[k] for k in DIST_KEYS}}
                       if ref.dist is not None else {}),
                    "sigma0": ref.sigma0, "free": list(ref.free),
                    "residuals": [{"id": i, "x": float(r[0]), "y": float(r[1])} for i, r in zip(ids, ref.residuals)]},
    }
    if args.json:
        emit(out)
        return EXIT_OK
    print(f"DLT ({est.method}, {len(ids)} points, sigma0 {est.sigma0:.6g}, condition {est.condition_number:.4g}):")
    print_matrix("", core.dlt_matrix(est.L))
    print("Residuals (observed - DLT), image units:")
    for i, r in zip(ids, est.residuals):
        print(f"  {i:>8} {r[0]:+.3e} {r[1]:+.3e}")
    print("IOP/EOP from every method:")
    print_methods(methods)
    print(f"Refined by the collinearity equations (sigma0 {ref.sigma0:.6g}; free IOP: {', '.join(free) or 'none'}):")
    ri, re, rs = iop_json(ref.iop), eop_json(ref.eop), std_json(ref.std)
    for k, v in list(ri.items()) + list(re.items()):
        print(f"  {k:<10} {v:18.8f}  " + (fmt_std(rs[k]) if k in re or k in free else "fixed"))
    if ref.dist is not None:
        for k, v in dist_json(ref.dist).items():
            print(f"  {k:<10} {v:18.8f}  " + (fmt_std(ref.std[k]) if k in free else "fixed"))
    return EXIT_OK
