"""``dltlab score DATASET``: a user's own detections, calibration, poses and DLT scored
against a dataset's truth (``dltlab.score``)."""

from ..errors import EXIT_FAIL, EXIT_OK
from .output import emit


def cmd_score(args):
    from ..score.run import GATES, lines, score, write

    limits = {k: getattr(args, k) for k in GATES}
    scores, rows, pm = score(args.dataset, args.detections, args.calibration, args.camera, args.poses, args.dlt,
                             args.pixel_origin, args.v_origin, args.align, args.unknown_ids, limits, args.out)
    if args.out:
        write(args.out, scores, rows, pm)
    if args.json:
        emit(scores)
    else:
        for line in lines(scores):
            print(line)
        if args.out:
            print(f"written to {args.out}/ (scores.json, score.html)")
    return EXIT_OK if scores["pass"] else EXIT_FAIL
