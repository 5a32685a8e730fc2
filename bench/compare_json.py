# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Compare two JSON documents numerically (e.g. ``wbv-ros analyze --json`` before and after).

Numbers agree when ``|a - b| <= rtol * max(|a|, |b|) + atol``; strings, booleans and nulls
must be equal; keys present on one side only are listed (``--allow-new`` accepts keys that
only the second document has: fields a change adds). Exit 0 when the documents agree, 1
otherwise, one line per difference.

Usage: ``python bench/compare_json.py before.json after.json [--rtol 1e-12] [--allow-new]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any


def differences(a: Any, b: Any, rtol: float = 1e-12, atol: float = 0.0,
                allow_new: bool = False, path: str = '$') -> list[str]:
    """
    Every place where two JSON trees differ.

    Parameters
    ----------
    a, b : JSON values
        Documents (as :func:`json.load` returns them).
    rtol, atol : float
        Relative and absolute tolerance of numbers.
    allow_new : bool
        Keys only in ``b`` are not differences.
    path : str
        Location of ``a`` and ``b`` in the documents (for the messages).

    Returns
    -------
    list of str
        One line per difference (empty when the trees agree).
    """
    num = (int, float)
    numbers = isinstance(a, num) and isinstance(b, num)
    if isinstance(a, bool) or isinstance(b, bool) or not numbers:
        if isinstance(a, dict) and isinstance(b, dict):
            out = []
            for k in a:
                if k not in b:
                    out.append(f'{path}.{k}: missing in the second document')
                else:
                    out += differences(a[k], b[k], rtol, atol, allow_new, f'{path}.{k}')
            if not allow_new:
                out += [f'{path}.{k}: only in the second document' for k in b if k not in a]
            return out
        if isinstance(a, list) and isinstance(b, list):
            if len(a) != len(b):
                return [f'{path}: {len(a)} items vs {len(b)}']
            out = []
            for i, (x, y) in enumerate(zip(a, b)):
                out += differences(x, y, rtol, atol, allow_new, f'{path}[{i}]')
            return out
        return [] if a == b else [f'{path}: {a!r} vs {b!r}']
    fa, fb = float(a), float(b)
    if math.isnan(fa) and math.isnan(fb) or fa == fb:
        return []
    if abs(fa - fb) <= rtol * max(abs(fa), abs(fb)) + atol:
        return []
    rel = abs(fa - fb) / max(abs(fa), abs(fb))
    return [f'{path}: {a!r} vs {b!r} (relative {rel:.3g})']


def main(argv: list[str] | None = None) -> int:
    """Compare the two files named on the command line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('before')
    ap.add_argument('after')
    ap.add_argument('--rtol', type=float, default=1e-12)
    ap.add_argument('--atol', type=float, default=0.0)
    ap.add_argument('--allow-new', action='store_true',
                    help='accept keys that only the second document has')
    args = ap.parse_args(argv)
    with open(args.before) as fa, open(args.after) as fb:
        diffs = differences(json.load(fa), json.load(fb), args.rtol, args.atol, args.allow_new)
    for d in diffs:
        print(d)
    print(f'{args.before} vs {args.after}: {len(diffs)} differences (rtol {args.rtol:g})')
    return 1 if diffs else 0


if __name__ == '__main__':
    sys.exit(main())
