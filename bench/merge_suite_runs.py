# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Merge JSON outputs of ``validate_diagnosis_bags.py`` runs and print the suite report.

Later runs replace a case id; concealment is recomputed from the kept bags where a run lacks it.

Run: ``python bench/merge_suite_runs.py RUN.json[:BAGDIR] ... [--json OUT]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from truthgen import cases as C  # noqa: E402
import validate_diagnosis_bags as V  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Command line entry."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('runs', nargs='+', help='RUN.json or RUN.json:BAGDIR (kept bags)')
    ap.add_argument('--json', type=Path, default=None)
    args = ap.parse_args(argv)
    cat = {c.cid: c for c in C.catalogue()}
    rows: dict[str, dict] = {}
    for spec in args.runs:
        path, _, bagdir = spec.partition(':')
        for r in json.loads(Path(path).read_text())['cases']:
            if 'concealment_detail' not in r and bagdir:
                side = json.loads((Path(bagdir) / r['cid'] / 'truth.json').read_text())
                case = cat[r['cid']]
                conc = V.concealment(case, side) if case.truth != 'none (clean)' else \
                    {'lambda': 0.0}
                r['concealment_detail'] = conc
                r['concealment'] = conc['lambda']
            rows[r['cid']] = r
    ordered = [rows[k] for k in sorted(rows)]
    rep = V.report(ordered)
    V.print_report(ordered, rep)
    if args.json:
        args.json.write_text(json.dumps({'cases': ordered, 'report': rep}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
