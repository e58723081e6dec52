"""The command line's parser: every command, its options and their help."""

import argparse

from .. import __version__, core
from ..dataset.poses import KINDS as POSE_KINDS
from ..errors import EXIT_BAD_INPUT
from ..formats.intrinsics import DEFAULT_PITCH_MM
from ..scene_file import ENGINES, MIN_VISIBLE
from .camera_command import FORMATS as CAMERA_FORMATS
from .camera_command import cmd_camera_export, cmd_camera_import
from .check_command import cmd_check
from .core_commands import cmd_decompose, cmd_estimate, cmd_forward, cmd_tables
from .dataset_command import cmd_dataset, cmd_dataset_verify
from .orientation_commands import cmd_intersect, cmd_resect
from .rig_command import cmd_rig
from .score_command import cmd_score

DESCRIPTION = ("dltlab: the collinearity equations and the 11-parameter DLT, checked end to end "
               "through Blender renders.")


class Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def add_dist(sp, what):
    sp.add_argument("--dist", nargs=5, type=float, metavar=("K1", "K2", "P1", "P2", "K3"),
                    help=f"{what}: Brown-Conrady coefficients in OpenCV's meaning and order, in its "
                         "normalised camera frame (docs/distortion.md)")


def build_parser():
    p = Parser(prog="dltlab", description=DESCRIPTION)
    p.add_argument("--version", action="version", version=f"dltlab {__version__}")
    sub = p.add_subparsers(dest="cmd", parser_class=Parser, title="commands", metavar="COMMAND")

    t = sub.add_parser("tables", help="recompute every table of the seed's Experimental Results")
    t.add_argument("--sigma-mm", type=float, default=0.005, help="image noise for the analysis' predicted std")
    t.set_defaults(func=cmd_tables)

    f = sub.add_parser("forward", help="DLT parameters (and image points) from IOP and EOP")
    f.add_argument("--iop", nargs=5, type=float, required=True, metavar=("XP", "YP", "CX", "CY", "ALPHA"))
    f.add_argument("--eop", nargs=6, type=float, required=True,
                   metavar=("X0", "Y0", "Z0", "OMEGA", "PHI", "KAPPA"), help="angles in degrees")
    f.add_argument("--points", help="CSV with header id,X,Y,Z")
    add_dist(f, "distort the projected points")
    f.set_defaults(func=cmd_forward)

    e = sub.add_parser("estimate", help="DLT, IOP/EOP by every method and the refinement from control points")
    e.add_argument("file", help="CSV with header id,X,Y,Z,x,y")
    e.add_argument("--method", choices=core.dlt.METHODS, default="normalized")
    e.add_argument("--sign-rule", choices=core.decomposition.SIGN_RULES, default=None,
                   help="how to fix the sign of lambda (default: depth of the control points)")
    e.add_argument("--free-iop", default="xp,yp,cx,cy,alpha",
                   help="comma-separated IOP, and distortion coefficients k1,k2,p1,p2,k3, to estimate in "
                        "the refinement ('' for EOP only)")
    add_dist(e, "known distortion of the image points (the refinement holds it fixed unless freed)")
    e.set_defaults(func=cmd_estimate)

    rs = sub.add_parser("resect", help="space resection: one camera's EOP from 3+ control points, known IOP")
    rs.add_argument("file", help="CSV with header id,X,Y,Z,x,y (image coordinates x right, y up)")
    rs.add_argument("--iop", nargs=5, type=float, required=True, metavar=("XP", "YP", "CX", "CY", "ALPHA"))
    add_dist(rs, "the camera's distortion")
    rs.add_argument("--free", default="",
                    help="comma-separated IOP (xp,yp,cx,cy,alpha) and distortion (k1,k2,p1,p2,k3) to "
                         "self-calibrate besides the EOP")
    rs.add_argument("--sigma-image", type=float,
                    help="a-priori image sigma (image units) for the std (default: the residuals' sigma0)")
    rs.set_defaults(func=cmd_resect)

    it = sub.add_parser("intersect", help="object points from their images in 2+ oriented cameras")
    it.add_argument("file", help="JSON: cameras (DLT or IOP/EOP with distortion) and observations "
                                 "(docs/orientation.md)")
    it.add_argument("--sigma-image", type=float,
                    help="a-priori image sigma (image units) for the points' std (default: sigma0 pooled "
                         "over all points' residuals)")
    it.set_defaults(func=cmd_intersect)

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
    c.add_argument("--full-frame", action="store_true",
                   help="render the whole frame (default: only the regions the targets cover, after a coarse "
                        "whole-frame pass that proves nothing lies outside them)")
    c.add_argument("--engine", choices=ENGINES, help="override the scene's engine")
    c.add_argument("--samples", type=int,
                   help="override the scene's sample count (with adaptive sampling, the most)")
    c.add_argument("--adaptive-threshold", type=float, metavar="T",
                   help="override the scene's Cycles adaptive-sampling noise threshold (0: off)")
    c.add_argument("--projection-depth", type=float, metavar="D",
                   help="the depth (ground units, along the optical axis) at which the recovered camera's "
                        "projection is judged over the frame (default: the used targets' median)")
    c.set_defaults(func=cmd_check)

    ds = sub.add_parser("dataset", help="render a synthetic dataset with exact ground truth "
                                         "('dltlab dataset verify DIR' re-checks one)")
    ds.add_argument("--scene", help="scene file (required)")
    ds.add_argument("--views", type=int, help="number of views (> 0, required)")
    ds.add_argument("--out", help="dataset folder (empty, or this dataset's for --resume; required)")
    ds.add_argument("--poses", choices=POSE_KINDS, default="random")
    ds.add_argument("--seed", type=int, default=0)
    ds.add_argument("--workers", type=int, default=1, help="worker processes, each with its own bpy")
    ds.add_argument("--shard", default="0/1", help="I/N: render views v with v %% N == I")
    ds.add_argument("--resume", action="store_true", help="finish a dataset a killed run left")
    ds.add_argument("--scheduler", help="run on Dask distributed: a scheduler address, or 'local' for a "
                                        "LocalCluster of --workers processes")
    ds.add_argument("--min-visible", type=int, default=MIN_VISIBLE, help="redraw views that see fewer targets")
    ds.add_argument("--box", type=float, help="random: position range per axis (ground units)")
    ds.add_argument("--jitter", type=float, help="random: look-at jitter (ground units)")
    ds.add_argument("--roll-deg", type=float, help="random: roll range (degrees)")
    ds.add_argument("--angle-deg", type=float,
                    help="random: omega/phi/kappa ranges around the declared ones (degrees), instead of look-at")
    ds.add_argument("--overlap", type=float, help="strip: forward overlap (0..1)")
    ds.add_argument("--side-overlap", type=float, help="strip: side overlap (0..1)")
    ds.add_argument("--strips", type=float, help="strip: number of strips")
    ds.add_argument("--max-tilt-deg", type=float, metavar="DEG",
                    help="calibration: the largest tilt of the optical axis to the board's normal, about both image "
                         "axes (0 <= DEG < 90; default 45)")
    ds.add_argument("--cells", metavar="NXxNY",
                    help="the frame's cells for the coverage (dataset.json, coverage.png) and the calibration "
                         "planner (default 8x6)")
    ds.add_argument("--vary-iop", action="store_true",
                    help="each view its own interior orientation, drawn from the seed and the view: principal "
                         "distance (cx and cy alike) within +-2 %%, principal point within +-1 %% of the frame's "
                         "width and height, each non-zero distortion coefficient within +-10 %% of its value")
    ds.add_argument("--full-frame", action="store_true",
                    help="render whole frames, not only the regions the targets cover (the same images, slower)")
    ds.add_argument("--jpeg-quality", type=int, metavar="Q",
                    help="write each view as NNNNNN.jpg at JPEG quality Q (1..100), 8-bit (a 16-bit image divided "
                         "by 257), instead of the PNG; detections are of the decoded JPEG")
    ds.set_defaults(func=cmd_dataset, parser=ds)
    ds_sub = ds.add_subparsers(dest="dataset_cmd", parser_class=Parser, title="subcommands", metavar="verify")
    v = ds_sub.add_parser("verify", help="re-check a dataset's checksums and ground truth")
    v.add_argument("dir")
    v.set_defaults(func=cmd_dataset_verify)

    sc = sub.add_parser("score", help="score your own detections, calibration, poses or DLT against a dataset's "
                                       "truth")
    sc.add_argument("dataset", help="a dltlab dataset folder (dltlab dataset --out)")
    sc.add_argument("--detections", metavar="CSV",
                    help="CSV with header image,id,u,v: image = the view's file name, u, v px (see --pixel-origin), "
                         "id = the scene's target id or ChArUco corner id")
    sc.add_argument("--calibration", metavar="FILE",
                    help="intrinsics: OpenCV YAML/XML/JSON (with stdDeviationsIntrinsics when it has them), COLMAP "
                         "cameras.txt, ROS camera_info, or aniposelib/FreeMoCap calibration.toml")
    sc.add_argument("--camera", metavar="ID",
                    help="which camera of the calibration file: a COLMAP camera id, or a calibration.toml camera's "
                         "name or section (default: the first)")
    sc.add_argument("--poses", metavar="FILE",
                    help="COLMAP images.txt, or CSV image,qw,qx,qy,qz,tx,ty,tz (world to camera, OpenCV axes)")
    sc.add_argument("--align", action="store_true",
                    help="--poses: also score after the similarity that best maps your centres onto the true ones")
    sc.add_argument("--dlt", metavar="CSV",
                    help="DLT coefficients as DLTdv, Argus and easyWand write them: 11 rows, one column per view")
    sc.add_argument("--pixel-origin", choices=("centre", "corner", "matlab"), default="centre",
                    help="where the files' first pixel centre is: centre (0, 0), OpenCV's, the default; corner "
                         "(0.5, 0.5), COLMAP's; matlab (1, 1); for --detections and --dlt")
    sc.add_argument("--v-origin", choices=("upper", "lower"), default="upper",
                    help="where v is counted from in --detections and --dlt: down from the top row (upper, the "
                         "default: OpenCV, DLTdv8) or up from the bottom row (lower: Argus, DLTdv 1-7)")
    sc.add_argument("--unknown-ids", choices=("error", "wrong"), default="error",
                    help="--detections: an id not in the scene is bad input (error, the default) or a wrong "
                         "detection (wrong)")
    sc.add_argument("--out", metavar="DIR", help="write scores.json, the per-item CSVs, calibration.png and "
                                                 "score.html here")
    gates = sc.add_argument_group("gates (exit 1 when a score is worse)")
    gates.add_argument("--max-rms", type=float, metavar="PX", help="detections: RMS error")
    gates.add_argument("--max-bias", type=float, metavar="PX", help="detections: length of the mean error")
    gates.add_argument("--max-wrong", type=int, metavar="N", help="detections: wrong reports")
    gates.add_argument("--max-missed", type=int, metavar="N", help="detections: missed targets")
    gates.add_argument("--max-frame-px", type=float, metavar="PX",
                       help="calibration: largest projection error over the frame (no rotation)")
    gates.add_argument("--max-covered-px", type=float, metavar="PX",
                       help="calibration: largest projection error where the targets were (no rotation)")
    gates.add_argument("--max-rotation-deg", type=float, metavar="DEG",
                       help="poses: largest rotation error (after the similarity with --align)")
    gates.add_argument("--max-position", type=float, metavar="L",
                       help="poses: largest position error, ground units (after the similarity with --align)")
    gates.add_argument("--max-dlt-rms", type=float, metavar="PX", help="dlt: reprojection RMS")
    sc.set_defaults(func=cmd_score)

    rg = sub.add_parser("rig", help="several cameras: calibrate each from a frame, measure test points in 3-D "
                                    "against the truth, write DLTdv, Argus and Anipose files")
    rg.add_argument("--rig", required=True, help="rig file (JSON: cameras, frame, test points or a wand)")
    rg.add_argument("--out", default="out/rig", help="output folder (default %(default)s)")
    rg.add_argument("--workers", type=int, metavar="N",
                    help="render processes (default: one per two cores, at most one per camera)")
    rg.set_defaults(func=cmd_rig)

    cm = sub.add_parser("camera", help="calibration files (OpenCV YAML/XML, COLMAP cameras.txt) to and from "
                                        "a scene file's camera block")
    cm_sub = cm.add_subparsers(dest="camera_cmd", parser_class=Parser, title="subcommands",
                               metavar="import|export", required=True)
    ci = cm_sub.add_parser("import", help="a calibration file as a scene file's camera block ({\"camera\": ...})")
    ci.add_argument("file", help="OpenCV FileStorage (.yml, .yaml, .xml, .json) or COLMAP cameras.txt (.txt)")
    ci.add_argument("--pixel-pitch-mm", type=float, default=DEFAULT_PITCH_MM, metavar="P",
                    help="pixel pitch for the mm values (default %(default)s; the render is the same for any)")
    ci.add_argument("--camera-id", type=int, metavar="N", help="COLMAP: the camera's id (default: the first)")
    ci.add_argument("--eop", nargs=6, type=float, metavar=("X0", "Y0", "Z0", "OMEGA", "PHI", "KAPPA"),
                    help="the pose (angles in degrees; default 0 0 0 0 0 0: the file has none)")
    ci.set_defaults(func=cmd_camera_import)
    ce = cm_sub.add_parser("export", help="a scene file's camera as DIR/opencv_camera.yml and DIR/colmap/cameras.txt")
    ce.add_argument("--scene", required=True,
                    help="scene file, or the {\"camera\": ...} object 'dltlab camera import --json' prints")
    ce.add_argument("--out", required=True, help="output folder")
    ce.add_argument("--format", choices=CAMERA_FORMATS, default="both",
                    help="which files (default both; a skewed camera has no COLMAP model)")
    ce.set_defaults(func=cmd_camera_export)
    for sp in (ci, ce):
        sp.add_argument("--json", action="store_true", help="print one JSON object")

    for sp in (t, f, e, rs, it, d, c, ds, sc, rg):
        sp.add_argument("--json", action="store_true", help="print one JSON object")
    # SUPPRESS: verify's own default must not undo `dataset --json verify DIR`
    v.add_argument("--json", action="store_true", default=argparse.SUPPRESS, help="print one JSON object")
    return p
