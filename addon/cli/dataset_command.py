"""``dltlab dataset`` and ``dltlab dataset verify DIR``."""

from ..errors import EXIT_FAIL, EXIT_OK
from .output import emit

POSE_OPTIONS = ("box", "jitter", "roll_deg", "angle_deg", "overlap", "side_overlap", "strips", "max_tilt_deg")


def cmd_dataset(args):
    from ..dataset.generate import generate

    missing = [f"--{k}" for k in ("scene", "views", "out") if getattr(args, k) is None]
    if missing:
        args.parser.error(f"the following arguments are required: {', '.join(missing)}")
    opts = {k: getattr(args, k) for k in POSE_OPTIONS}
    summary = generate(args.scene, args.views, args.out, args.poses, args.seed, args.workers, args.shard,
                               args.resume, args.min_visible, progress=not args.json, scheduler=args.scheduler,
                               vary_iop=args.vary_iop, full_frame=args.full_frame,
                               jpeg_quality=args.jpeg_quality, cells=args.cells, **opts)
    if args.json:
        emit(summary)
    else:
        print(f"{summary['present']} of {summary['views']} views present ({summary['rendered']} rendered now, "
              f"{summary['redrawn']} redrawn, shard {summary['shard']})"
              + ("; manifest written" if summary["complete"] else "; run the other shards to complete it"))
    return EXIT_OK


def cmd_dataset_verify(args):
    from ..dataset.manifest import verify

    ok, problems = verify(args.dir)
    if args.json:
        emit({"ok": ok, "problems": problems})
    else:
        for p in problems:
            print(p)
        print(f"{args.dir}: {'OK' if ok else f'{len(problems)} problem(s)'}")
    return EXIT_OK if ok else EXIT_FAIL
