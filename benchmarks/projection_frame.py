"""The recovered camera over the whole frame, on every shipped scene: the projection block
of ``dltlab check`` (``check.projection``) at the default settings.

For each scene in ``scenes/`` it runs the check's loop (render, detection, DLT,
refinement) and prints the detection RMS, the true projection error over the frame (its
maximum and RMS) and inside the used targets' hull (its maximum), the predicted sigma's
maximum over the frame and inside the hull, the share of the grid within 3 predicted
sigmas, and whether the check passes (the projection's two tests included). The table goes
to docs/benchmarks/check.md (``_docs.write_table``) after a run of every scene, and
distorted-oblique's projection.png to docs/images/projection_distorted_oblique.png.

    python benchmarks/projection_frame.py [--scenes NAME ...]
"""

import argparse
import sys
import tempfile
from pathlib import Path

from dltlab.atomic import write_with

ROOT = Path(__file__).resolve().parents[1]
FIGURE_SCENE, FIGURE_NAME = "distorted-oblique", "projection_distorted_oblique.png"


def main(argv=None):
    names = sorted(p.stem for p in (ROOT / "scenes").glob("*.json"))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", nargs="+", default=names, choices=names, metavar="NAME")
    a = ap.parse_args(argv)
    from dltlab.check import loop

    header = ["scene", "detection RMS px", "true error max (frame)", "RMS (frame)", "max (hull)",
              "sigma max (frame)", "sigma max (hull)", "within 3 sigma", "pass"]
    print(f"{'scene':<18} {'rms_px':>7} {'max_frame':>10} {'rms_frame':>10} {'max_covered':>11} "
          f"{'sigma_frame':>11} {'sigma_cov':>10} {'within3':>8} pass")
    rows, figure = [], None
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.scenes:
            rep = loop.run_check(ROOT / "scenes" / f"{name}.json", Path(tmp) / name, progress=False)
            p = rep["projection"]
            e, s = p["true_error_px"], p["predicted_sigma_px"]
            print(f"{name:<18} {rep['detection_rms_px']:7.4f} {e['max_frame']:10.4f} {e['rms_frame']:10.4f} "
                  f"{e['max_covered']:11.4f} {s['max_frame']:11.4f} {s['max_covered']:10.4f} "
                  f"{p['within_3sigma_fraction']:8.3f} {rep['pass']}", flush=True)
            rows.append([name, f"{rep['detection_rms_px']:.4f}", f"{e['max_frame']:.4f}", f"{e['rms_frame']:.4f}",
                         f"{e['max_covered']:.4f}", f"{s['max_frame']:.4f}", f"{s['max_covered']:.4f}",
                         f"{p['within_3sigma_fraction']:.3f}", "yes" if rep["pass"] else "no"])
            if name == FIGURE_SCENE:
                figure = (Path(tmp) / name / "projection.png").read_bytes()
    from _docs import DOCS, documented_run, markdown_table, write_table  # benchmarks/ is sys.path[0]

    if documented_run(ap, a):
        write_table("benchmarks/check", "projection-frame", markdown_table(header, rows))
        write_with(DOCS / "images" / FIGURE_NAME, lambda tmp: Path(tmp).write_bytes(figure))
    return 0


if __name__ == "__main__":
    sys.exit(main())
