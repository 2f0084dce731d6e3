#!/usr/bin/python3
"""Two timeseries.csv agree: the same columns and rows, every value within --rtol relative to
the largest magnitude of its quantity (a column, or the three components of a vector: a
component that is zero by symmetry is judged by the vector's size, not by its round-off).
Exit 0 if they agree, 1 (with the worst column) if not."""
import argparse
import csv
import sys


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--min-rows", type=int, default=2)
    args = ap.parse_args()
    ha, ra = read(args.a)
    hb, rb = read(args.b)
    if ha != hb:
        sys.exit(f"columns differ: {ha} vs {hb}")
    if len(ra) != len(rb) or len(ra) < args.min_rows:
        sys.exit(f"rows: {len(ra)} vs {len(rb)} (at least {args.min_rows} expected)")
    def quantity(name):  # cell0_ux -> cell0_u, cell0_x -> cell0_
        return name[:-1] if name.startswith("cell") and name[-1] in "xyz" else name

    scales = {}
    for j, name in enumerate(ha):
        q = quantity(name)
        scales[q] = max(scales.get(q, 1e-300), max(abs(r[j]) for r in ra))
    worst, where = 0.0, ""
    for j, name in enumerate(ha):
        scale = scales[quantity(name)]
        for ia, ib in zip(ra, rb):
            d = abs(ia[j] - ib[j]) / scale
            if d > worst:
                worst, where = d, f"{name} at step {ia[0]:g}"
    print(f"{len(ra)} rows x {len(ha)} columns, largest relative difference {worst:.3g}"
          + (f" ({where})" if where else ""))
    sys.exit(0 if worst <= args.rtol else 1)


if __name__ == "__main__":
    main()
