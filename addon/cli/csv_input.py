"""Control-point and object-point CSV files: a header, then one row per point."""

import csv
import math

import numpy as np

from ..errors import InputError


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
