"""What every command prints with --json: one JSON object on stdout.

An infinite value is an unknown (a standard deviation without redundancy, ``core``'s
+inf) and is written as null. NaN is never written: core does not return it silently, so
one here is a bug, and ``json`` refuses it loudly."""

import json
import sys

from ..atomic import infinities_to_null


def emit(obj):
    json.dump(infinities_to_null(obj), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")
