"""What every command prints with --json: one JSON object on stdout."""

import json
import sys


def emit(obj):
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")
