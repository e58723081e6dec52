"""The measuring commands: ``resect`` (one camera from control, known IOP) and
``intersect`` (points from several oriented cameras). No Blender.

Image coordinates are the seed's (``dltlab.core``: x right, y up, image units); the
docs/orientation.md gives the mapping to and from OpenCV's pixels.
"""

import json
import math
import sys
import warnings

import jsonschema
import numpy as np

from .. import core
from ..errors import EXIT_OK, InputError
from ..vocabulary import EOP_KEYS
from .csv_input import read_csv
from .output import emit
from .serialise import DIST_KEYS, cli_distortion, dist_json, eop_json, iop_json, std_json
from .text import fmt, fmt_std


def _finite_or_none(v):
    return float(v) if math.isfinite(v) else None


def _free(text):
    names = tuple(n.strip() for n in text.split(",") if n.strip()) if text else ()
    allowed = core.resection.IOP_NAMES + DIST_KEYS
    bad = [n for n in names if n not in allowed]
    if bad:
        raise InputError(f"--free: unknown parameter(s) {bad}; choose from {', '.join(allowed)}")
    return names


def cmd_resect(args):
    ids, data = read_csv(args.file, ("id", "X", "Y", "Z", "x", "y"))
    XYZ, xy = data[:, :3], data[:, 3:]
    iop = core.Iop(*args.iop)
    dist = cli_distortion(args.dist)
    free = _free(args.free)
    sigma = _sigma_image(args.sigma_image)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", core.resection.AmbiguityWarning)
        r = core.resect(XYZ, xy, iop, dist, free=free, sigma_image=sigma, ids=ids)
    printed = []
    for w in caught:
        if issubclass(w.category, core.resection.AmbiguityWarning):
            print(f"warning: {w.message}", file=sys.stderr)
            printed.append(str(w.message))
    std_all = std_json(r.std)
    std = {k: _finite_or_none(std_all[k]) for k in EOP_KEYS}
    out = {"eop": eop_json(r.eop), "std": std, "sigma0": r.sigma0,
           "residuals": [{"id": i, "dx": float(d[0]), "dy": float(d[1])} for i, d in zip(ids, r.residuals)],
           "start": r.start, "warnings": list(r.warnings), "free": list(r.free)}
    free_iop = [n for n in free if n in core.resection.IOP_NAMES]
    free_dist = [n for n in free if n in DIST_KEYS]
    if free_iop:
        out["iop"] = iop_json(r.iop)
        out["iop_std"] = {k: _finite_or_none(std_all[k]) for k in ("xp", "yp", "cx", "cy", "alpha")}
    if r.dist is not None:
        out["dist"] = dist_json(r.dist)
        if free_dist:
            out["dist_std"] = {k: _finite_or_none(r.std[k]) for k in DIST_KEYS}
    if args.json:
        emit(out)
        return EXIT_OK
    print(f"Space resection of {len(ids)} points (start: {r.start}; sigma0 {r.sigma0:.6g} image units; "
          f"free besides the EOP: {', '.join(free) or 'none'})")
    rows = [(k, v, std[k]) for k, v in out["eop"].items()]
    rows += [(k, v, out["iop_std"][k] if k in free else "fixed") for k, v in out.get("iop", {}).items()]
    rows += [(k, v, out["dist_std"][k] if k in free else "fixed") for k, v in out.get("dist", {}).items()]
    for k, v, s in rows:
        s = fmt_std(float("inf")) if s is None else s if isinstance(s, str) else fmt_std(s)
        print(f"  {k:<10} {fmt(v, 18, 8)}  {s}")
    print("Residuals (observed - reprojected), image units:")
    for res in out["residuals"]:
        print(f"  {res['id']:>8} {res['dx']:+.3e} {res['dy']:+.3e}")
    for w in r.warnings:
        if w not in printed:
            print(f"note: {w}")
    return EXIT_OK


_ID = {"type": ["string", "integer"]}
_NUM = {"type": "number"}
INTERSECT_SCHEMA = {
    "type": "object",
    "required": ["cameras", "observations"],
    "additionalProperties": False,
    "properties": {
        "cameras": {"type": "array", "minItems": 2, "items": {
            "type": "object",
            "required": ["id"],
            "properties": {
                "id": _ID,
                "dlt": {"type": "array", "items": _NUM, "minItems": 11, "maxItems": 11},
                "reflected": {"type": "boolean"},
                "iop": {"type": "object", "additionalProperties": False,
                        "required": ["xp", "yp", "cx", "cy"],
                        "properties": {k: _NUM for k in ("xp", "yp", "cx", "cy", "alpha")}},
                "eop": {"type": "object", "additionalProperties": False, "required": list(EOP_KEYS),
                        "properties": {k: _NUM for k in EOP_KEYS}},
                "dist": {"type": "array", "items": _NUM, "minItems": 5, "maxItems": 5},
            },
            "additionalProperties": False,
            "oneOf": [{"required": ["dlt"], "not": {"anyOf": [{"required": ["iop"]}, {"required": ["eop"]},
                                                              {"required": ["dist"]}]}},
                      {"required": ["iop", "eop"], "not": {"anyOf": [{"required": ["dlt"]},
                                                                     {"required": ["reflected"]}]}}],
        }},
        "observations": {"type": "array", "minItems": 2, "items": {
            "type": "object", "required": ["point", "camera", "x", "y"], "additionalProperties": False,
            "properties": {"point": _ID, "camera": _ID, "x": _NUM, "y": _NUM}}},
    },
}


def _reject_constant(name):
    raise InputError(f"{name} is not a finite number; JSON numbers must be finite")


def read_intersect_file(path):
    """(cameras {id: core camera}, observations [(point, camera, x, y)]) from the JSON file;
    InputError (one line) on any problem."""
    try:
        with open(path) as fh:
            data = json.load(fh, parse_constant=_reject_constant)
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path} is not a UTF-8 text file") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    errors = list(jsonschema.Draft202012Validator(INTERSECT_SCHEMA).iter_errors(data))
    if errors:
        err = jsonschema.exceptions.best_match(errors)
        where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err.absolute_path).lstrip(".")
        msg = err.message if err.validator != "oneOf" else \
            "a camera has either 'dlt' (L1..L11, optionally 'reflected') or 'iop' and 'eop' (and optionally " \
            "'dist'), not both"
        raise InputError(f"{path}: {where or 'file'}: {msg}")
    cameras = {}
    for k, c in enumerate(data["cameras"]):
        if c["id"] in cameras:
            raise InputError(f"{path}: cameras[{k}]: duplicate camera id {c['id']!r}")
        if "dlt" in c:
            try:
                cameras[c["id"]] = core.intersection.Camera.from_dlt(c["dlt"], reflected=c.get("reflected", False))
            except InputError as exc:
                raise InputError(f"{path}: cameras[{k}]: {exc}") from None
        else:
            i, e = c["iop"], c["eop"]
            iop = core.Iop(i["xp"], i["yp"], i["cx"], i["cy"], i.get("alpha", 0.0))
            eop = core.Eop.from_degrees(*(e[k] for k in EOP_KEYS))
            cameras[c["id"]] = (iop, eop, cli_distortion(c.get("dist")))
    obs = [(o["point"], o["camera"], o["x"], o["y"]) for o in data["observations"]]
    return cameras, obs


def _sigma_image(value):
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InputError(f"--sigma-image must be a positive number (image units); got {value}")
    return value


def cmd_intersect(args):
    cameras, obs = read_intersect_file(args.file)
    sigma = _sigma_image(args.sigma_image)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", core.intersection.IntersectionWarning)
        res = core.intersect(cameras, obs, sigma_image=sigma)
    for w in caught:
        if issubclass(w.category, core.intersection.IntersectionWarning):
            print(f"warning: {w.message}", file=sys.stderr)
    points = []
    for p in res.points():
        ok = bool(np.all(np.isfinite(p.XYZ)))
        points.append({"id": p.id, **{k: float(v) if ok else None for k, v in zip("XYZ", p.XYZ)},
                       "std": [_finite_or_none(s) for s in p.std], "rms": _finite_or_none(p.rms),
                       "rays": p.rays, "min_angle_deg": math.degrees(p.min_angle_rad),
                       "max_angle_deg": math.degrees(p.max_angle_rad), "weak": p.weak, "reason": p.reason})
    out = {"points": points, "sigma": _finite_or_none(res.sigma),
           "sigma_source": "a priori (--sigma-image)" if args.sigma_image is not None else "pooled a-posteriori sigma0"}
    if args.json:
        emit(out)
        return EXIT_OK
    print(f"Intersection of {len(points)} point(s) from {len(cameras)} cameras "
          f"(std from the {out['sigma_source']}: {res.sigma:.4g} image units)")
    print(f"  {'id':>8} {'X':>16} {'Y':>16} {'Z':>16} {'sX':>9} {'sY':>9} {'sZ':>9} {'rms':>9} rays  min/max angle")
    for p in points:
        xyz = " ".join("            none" if p[k] is None else fmt(p[k], 16, 6) for k in "XYZ")
        std = " ".join("     none" if s is None else f"{s:9.2e}" for s in p["std"])
        rms = "     none" if p["rms"] is None else f"{p['rms']:9.2e}"
        line = (f"  {p['id']!s:>8} {xyz} {std} {rms} {p['rays']:4d}  "
                f"{p['min_angle_deg']:.2f}/{p['max_angle_deg']:.2f} deg")
        print(line + (f"  WEAK: {p['reason']}" if p["weak"] else ""))
    return EXIT_OK
