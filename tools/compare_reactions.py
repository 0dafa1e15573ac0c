"""Two runs' reactions.csv side by side: per load step the relative difference of one reaction
column, and the first step where it exceeds a tolerance (how far two runs that should agree
do, and from where).

    python tools/compare_reactions.py RUN_A/reactions.csv RUN_B/reactions.csv [--column F_top_y]
"""

import argparse
import csv
import sys


def rows(path: str, column: str) -> list[float]:
    with open(path, newline="") as fh:
        data = list(csv.DictReader(fh))
    if data and column not in data[0]:
        raise SystemExit(f"{path}: no column {column!r}; columns: {', '.join(data[0])}")
    return [float(r[column]) for r in data]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--column", default="F_top_y")
    ap.add_argument("--tol", type=float, default=1e-12, help="relative difference called a difference")
    args = ap.parse_args(argv)
    a, b = rows(args.a, args.column), rows(args.b, args.column)
    first = None
    print(f"step | {args.column} (a) | {args.column} (b) | |a - b| / |a|")
    for i, (x, y) in enumerate(zip(a, b)):
        rel = abs(x - y) / abs(x) if x != 0 else abs(x - y)
        if first is None and rel > args.tol:
            first = i
        print(f"{i} | {x!r} | {y!r} | {rel:.3g}")
    n = min(len(a), len(b))
    print(f"{n} common steps; first step differing by more than {args.tol:g}: {first}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
