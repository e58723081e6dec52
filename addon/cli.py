"""The ``dltlab`` command: a thin layer over dltlab.core (and, for ``check``, the
Blender loop). Every subcommand takes --json and then prints one JSON object on stdout.
Angles on the command line and in JSON are degrees; lengths as given (mm, m).

Bad input (unreadable file, wrong header, too few points, coplanar points, NaN, ...)
prints one line on stderr and exits 2; no traceback.
"""

import argparse
import csv
import json
import math
import re
import sys
import warnings

import numpy as np

from . import core
from .core import experiments
from .core.dlt import NearDegenerateWarning
from .core.errors import InputError

EXIT_OK, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2


# ---------------------------------------------------------------- JSON helpers
def iop_json(iop):
    return {"xp": iop.xp, "yp": iop.yp, "cx": iop.cx, "cy": iop.cy, "alpha": iop.alpha}


def eop_json(eop):
    return {"X0": eop.X0, "Y0": eop.Y0, "Z0": eop.Z0, "omega_deg": math.degrees(eop.omega_rad),
            "phi_deg": math.degrees(eop.phi_rad), "kappa_deg": math.degrees(eop.kappa_rad)}


def decomposition_json(d):
    out = {"iop": iop_json(d.iop()), "eop": eop_json(d.eop()), "K": d.K.tolist(), "R": d.R.tolist(),
           "lambda": float(d.lam), "sign_rule": d.sign_rule}
    if d.K_raw is not None:
        out["K_raw"] = d.K_raw.tolist()
        out["R_raw"] = d.R_raw.tolist()
        out["det_R_raw"] = float(np.linalg.det(d.R_raw))
    return out


def all_methods(L, XYZ=None, sign_rule=None):
    return {m: core.decompose(L, m, sign_rule=sign_rule, XYZ=XYZ) for m in core.decomposition.METHODS}


def std_json(std):
    out = {k: std[k] for k in ("xp", "yp", "cx", "cy", "alpha", "X0", "Y0", "Z0")}
    for a in ("omega", "phi", "kappa"):
        out[f"{a}_deg"] = math.degrees(std[f"{a}_rad"])
    return out


# ---------------------------------------------------------------- input files
def read_csv(path, columns):
    """Rows of a CSV file whose header is exactly ``columns``: (ids, float array)."""
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path} is not a text CSV file") from None
    if not rows:
        raise InputError(f"{path} is empty; expected the header {','.join(columns)}")
    header = [h.strip() for h in rows[0]]
    if header != list(columns):
        raise InputError(f"{path}: header is {','.join(header)!r}; expected {','.join(columns)!r}")
    ids, vals = [], []
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(columns):
            raise InputError(f"{path} line {n}: {len(row)} fields; expected {len(columns)}")
        ids.append(row[0].strip())
        try:
            v = [float(c) for c in row[1:]]
        except ValueError:
            raise InputError(f"{path} line {n}: not a number in {row[1:]}") from None
        for name, x in zip(columns[1:], v):
            if not math.isfinite(x):
                raise InputError(f"{path} line {n} (id {ids[-1]}): {name} is {x}, not a finite number")
        vals.append(v)
    return ids, np.array(vals, dtype=float).reshape(-1, len(columns) - 1)


# ---------------------------------------------------------------- text output
def fmt(x, width=16, prec=8):
    return f"{round(float(x), prec) + 0.0:{width}.{prec}f}"  # + 0.0: no "-0.0"


def print_matrix(title, M, indent="  "):
    print(f"{indent}{title}")
    for row in np.atleast_2d(M):
        print(indent + "  " + " ".join(fmt(v) for v in row))


def print_methods(methods):
    names = list(methods)
    print(f"  {'parameter':<12}" + "".join(f"{n:>18}" for n in names))
    rows = [("xp", "iop"), ("yp", "iop"), ("cx", "iop"), ("cy", "iop"), ("alpha", "iop"),
            ("X0", "eop"), ("Y0", "eop"), ("Z0", "eop"), ("omega_deg", "eop"), ("phi_deg", "eop"),
            ("kappa_deg", "eop")]
    js = {n: decomposition_json(d) for n, d in methods.items()}
    for key, group in rows:
        print(f"  {key:<12}" + "".join(f"{js[n][group][key]:18.8f}" for n in names))
    print(f"  {'sign rule':<12}" + "".join(f"{js[n]['sign_rule']:>18}" for n in names))


# ---------------------------------------------------------------- subcommands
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
          "translates the image, so the least-squares precision does not change (see README).")
    print(f"\n{sum(c.ok for c in checks)} of {len(checks)} tables match"
          f" ({sum(c.printed is not None for c in checks)} printed)" + ("" if ok else "  FAIL"))
    return EXIT_OK if ok else EXIT_FAIL


def cmd_forward(args):
    iop = core.Iop(*args.iop)
    X0, Y0, Z0, w, p, k = args.eop
    eop = core.Eop.from_degrees(X0, Y0, Z0, w, p, k)
    L = core.dlt_from_orientation(iop, eop)
    out = {"dlt": L.tolist(), "K": iop.K.tolist(), "R": eop.R_image_to_ground.tolist()}
    if args.points:
        ids, X = read_csv(args.points, ("id", "X", "Y", "Z"))
        proj = core.project(X, iop, eop)
        out["points"] = [{"id": i, "x": float(xy[0]) if f else None, "y": float(xy[1]) if f else None,
                          "behind_camera": not bool(f)} for i, xy, f in zip(ids, proj.xy, proj.in_front)]
    if args.json:
        emit(out)
        return EXIT_OK
    print("DLT parameters (L12 = 1):")
    print_matrix("", core.dlt_matrix(L))
    for pt in out.get("points", []):
        if pt["behind_camera"]:
            print(f"  point {pt['id']}: behind the camera")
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
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NearDegenerateWarning)
        est = core.estimate_dlt(XYZ, xy, method=args.method, ids=ids)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    methods = all_methods(est.L, XYZ=XYZ, sign_rule=args.sign_rule)
    free = tuple(n for n in args.free_iop.split(",") if n) if args.free_iop else ()
    start = methods["closed_form"]
    ref = core.refine(XYZ, xy, start.iop(), start.eop(), free_iop=free, ids=ids)
    out = {
        "dlt": est.L.tolist(), "dlt_method": est.method, "dlt_std": est.std.tolist(),
        "sigma0": est.sigma0, "condition_number": est.condition_number, "warnings": est.warnings,
        "residuals": [{"id": i, "x": float(r[0]), "y": float(r[1])} for i, r in zip(ids, est.residuals)],
        "methods": {m: decomposition_json(d) for m, d in methods.items()},
        "refined": {"iop": iop_json(ref.iop), "eop": eop_json(ref.eop), "std": std_json(ref.std),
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
        print(f"  {k:<10} {v:18.8f}  +- {rs[k]:.3e}")
    return EXIT_OK


def cmd_check(args):
    from . import pipeline

    if args.samples is not None and args.samples < 1:
        raise InputError(f"--samples must be >= 1; got {args.samples}")
    rep = pipeline.run_check(args.scene, args.out, noise_free=args.noise_free, progress=True,
                             engine=args.engine, samples=args.samples)
    if args.json:
        emit(rep)
    else:
        print(f"{rep['scene']}: {'PASS' if rep['pass'] else 'FAIL'}  ({rep['camera_model']} camera, "
              f"{rep['observations']})")
        t = rep["targets"]
        print(f"targets declared {t['declared']}, detected {t['detected']}, used {t['used']}; "
              f"missing {t['missing']}, duplicated {t['duplicated']}, ambiguous {t['ambiguous']}")
        print(f"detection RMS {rep['detection_rms_px']:.4f} px, max {rep['detection_max_px']:.4f} px")
        print(f"  {'parameter':<10} {'truth':>16} {'recovered':>16} {'error':>11} {'sigma':>10} {'err/sig':>8}")
        for k, r in rep["parameters"].items():
            print(f"  {k:<10} {r['truth']:16.8f} {r['recovered']:16.8f} {r['error']:+11.3e} "
                  f"{r['sigma']:10.3e} {r['error_over_sigma']:+8.2f}")
        for f in rep["failures"]:
            print(f"  fails: {f}")
        ts = rep["timing_s"]
        print(f"time {ts['total']:.2f} s (render {ts['render']:.2f} s, outside {ts['outside_render']:.2f} s); "
              f"wrote {args.out}/report.json")
    return EXIT_OK if rep["pass"] else EXIT_FAIL


def emit(obj):
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


# ---------------------------------------------------------------- parser
class _Parser(argparse.ArgumentParser):
    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        # argparse takes "-2.6e-05" for an option; DLT parameters are often printed so.
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")

    def error(self, message):  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def build_parser():
    p = _Parser(prog="dltlab", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)

    t = sub.add_parser("tables", help="recompute every table of the seed's Experimental Results")
    t.add_argument("--sigma-mm", type=float, default=0.005, help="image noise for the analysis' predicted std")
    t.set_defaults(func=cmd_tables)

    f = sub.add_parser("forward", help="DLT parameters (and image points) from IOP and EOP")
    f.add_argument("--iop", nargs=5, type=float, required=True, metavar=("XP", "YP", "CX", "CY", "ALPHA"))
    f.add_argument("--eop", nargs=6, type=float, required=True,
                   metavar=("X0", "Y0", "Z0", "OMEGA", "PHI", "KAPPA"), help="angles in degrees")
    f.add_argument("--points", help="CSV with header id,X,Y,Z")
    f.set_defaults(func=cmd_forward)

    e = sub.add_parser("estimate", help="DLT, IOP/EOP by every method and the refinement from control points")
    e.add_argument("file", help="CSV with header id,X,Y,Z,x,y")
    e.add_argument("--method", choices=core.dlt.METHODS, default="normalized")
    e.add_argument("--sign-rule", choices=core.decomposition.SIGN_RULES, default=None,
                   help="how to fix the sign of lambda (default: depth of the control points)")
    e.add_argument("--free-iop", default="xp,yp,cx,cy,alpha",
                   help="comma-separated IOP to estimate in the refinement ('' for EOP only)")
    e.set_defaults(func=cmd_estimate)

    d = sub.add_parser("decompose", help="IOP and EOP from L1..L11 by every method")
    d.add_argument("L", nargs=11, type=float, metavar="L")
    d.add_argument("--sign-rule", choices=core.decomposition.SIGN_RULES, default=None,
                   help="how to fix the sign of lambda (default: det, i.e. a proper rotation)")
    d.set_defaults(func=cmd_decompose)

    c = sub.add_parser("check", help="render the scene in Blender, detect, recover the camera, compare")
    c.add_argument("--scene", help="scene file (default: the built-in seed Exp. 1 scene)")
    c.add_argument("--out", default="out", help="output folder (render.png, overlay.png, report.json, report.md)")
    c.add_argument("--noise-free", action="store_true",
                   help="use the true projections of Blender's camera instead of rendering")
    c.add_argument("--engine", choices=("CYCLES", "BLENDER_WORKBENCH"), help="override the scene's engine")
    c.add_argument("--samples", type=int, help="override the scene's sample count")
    c.set_defaults(func=cmd_check)

    ds = sub.add_parser("dataset", help="render a synthetic dataset with exact ground truth "
                                         "('dltlab dataset verify DIR' re-checks one)")
    ds.add_argument("--scene", required=True, help="scene file")
    ds.add_argument("--views", type=int, required=True, help="number of views (> 0)")
    ds.add_argument("--out", required=True, help="dataset folder (empty, or this dataset's for --resume)")
    ds.add_argument("--poses", choices=("random", "orbit", "strip"), default="random")
    ds.add_argument("--seed", type=int, default=0)
    ds.add_argument("--workers", type=int, default=1, help="worker processes, each with its own bpy")
    ds.add_argument("--shard", default="0/1", help="I/N: render views v with v %% N == I")
    ds.add_argument("--resume", action="store_true", help="finish a dataset a killed run left")
    ds.add_argument("--scheduler", help="run on Dask distributed: a scheduler address, or 'local' for a "
                                        "LocalCluster of --workers processes")
    ds.add_argument("--min-visible", type=int, default=6, help="redraw views that see fewer targets")
    ds.add_argument("--box", type=float, help="random: position range per axis (ground units)")
    ds.add_argument("--jitter", type=float, help="random: look-at jitter (ground units)")
    ds.add_argument("--roll-deg", type=float, help="random: roll range (degrees)")
    ds.add_argument("--angle-deg", type=float,
                    help="random: omega/phi/kappa ranges around the declared ones (degrees), instead of look-at")
    ds.add_argument("--overlap", type=float, help="strip: forward overlap (0..1)")
    ds.add_argument("--side-overlap", type=float, help="strip: side overlap (0..1)")
    ds.add_argument("--strips", type=float, help="strip: number of strips")
    ds.set_defaults(func=cmd_dataset)

    for sp in (t, f, e, d, c, ds):
        sp.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def build_verify_parser():
    v = _Parser(prog="dltlab dataset verify", description="re-check a dataset's files and ground truth")
    v.add_argument("dir")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=cmd_dataset_verify, cmd="dataset verify")
    return v


def cmd_dataset(args):
    from . import dataset

    opts = {k: getattr(args, k) for k in ("box", "jitter", "roll_deg", "angle_deg", "overlap", "side_overlap",
                                          "strips")}
    summary = dataset.generate(args.scene, args.views, args.out, args.poses, args.seed, args.workers, args.shard,
                               args.resume, args.min_visible, progress=not args.json, scheduler=args.scheduler,
                               **opts)
    if args.json:
        emit(summary)
    else:
        print(f"{summary['present']} of {summary['views']} views present ({summary['rendered']} rendered now, "
              f"{summary['redrawn']} redrawn, shard {summary['shard']})"
              + ("; manifest written" if summary["complete"] else "; run the other shards to complete it"))
    return EXIT_OK


def cmd_dataset_verify(args):
    from . import dataset

    ok, problems = dataset.verify(args.dir)
    if args.json:
        emit({"ok": ok, "problems": problems})
    else:
        for p in problems:
            print(p)
        print(f"{args.dir}: {'OK' if ok else f'{len(problems)} problem(s)'}")
    return EXIT_OK if ok else EXIT_FAIL


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:2] == ["dataset", "verify"]:
        args = build_verify_parser().parse_args(argv[2:])
    else:
        args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        print(f"dltlab {args.cmd}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
