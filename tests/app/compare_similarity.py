#!/usr/bin/python3
"""Similarity scaling is sound: a run at similarity factor 1 and one at factor s of the same case
(s times the drive, moduli scaled to keep the capillary number) give the same Gamma(t*) and
u/U_max(t*) within --tol (relative), at every output row with t* >= --from. The rows must be
at the same t* (output_every s times smaller in the scaled run). Before --from the start-up
differs: the flow's viscous start-up takes the same number of steps at any s, s times more t*."""
import argparse
import csv
import json
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("unscaled")
    ap.add_argument("scaled")
    ap.add_argument("--tol", type=float, default=0.02)
    ap.add_argument("--from", dest="start", type=float, default=0.3)
    a = ap.parse_args()
    runs = []
    for d in (a.unscaled, a.scaled):
        s = json.load(open(f"{d}/summary.json"))
        rows = list(csv.DictReader(open(f"{d}/timeseries.csv")))
        runs.append((s, rows))
    (s1, r1), (ss, rs) = runs
    factor = ss["similarity_factor"] / s1["similarity_factor"]
    if factor <= 1 or len(r1) != len(rs):
        sys.exit(f"expected a scaled run of the same rows: factor {factor}, rows {len(r1)}, {len(rs)}")
    u1, us = s1["u_max_poiseuille"], ss["u_max_poiseuille"]
    print(f"similarity factor {factor:g}: U_max {u1:.4g} -> {us:.4g}, "
          f"Re of the cell {s1['cells'][0]['re']:.3g} -> {ss['cells'][0]['re']:.3g}, "
          f"Ca {s1['cells'][0]['capillary_number']:.4g} -> {ss['cells'][0]['capillary_number']:.4g}")
    worst = {"gamma": 0.0, "u": 0.0}
    compared = 0
    for p, q in zip(r1, rs):
        t1, ts = float(p["t_star"]), float(q["t_star"])
        if abs(t1 - ts) > 1e-9 * max(1.0, t1):
            sys.exit(f"rows at t* {t1} and {ts}: not the same times")
        if t1 < a.start:
            continue
        compared += 1
        g = abs(float(q["cell0_gamma"]) / float(p["cell0_gamma"]) - 1)
        u = abs((float(q["cell0_ux"]) / us) / (float(p["cell0_ux"]) / u1) - 1)
        worst["gamma"], worst["u"] = max(worst["gamma"], g), max(worst["u"], u)
        print(f"  t* {t1:.3f}: Gamma {float(p['cell0_gamma']):.5f} / {float(q['cell0_gamma']):.5f}, "
              f"u/U_max {float(p['cell0_ux']) / u1:.5f} / {float(q['cell0_ux']) / us:.5f}")
    print(f"largest differences from t* = {a.start}: Gamma {worst['gamma']:.2%}, u/U_max {worst['u']:.2%}"
          f" ({compared} rows; allowed {a.tol:.0%})")
    sys.exit(0 if compared >= 2 and max(worst.values()) <= a.tol else 1)


if __name__ == "__main__":
    main()
