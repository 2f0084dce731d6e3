#!/usr/bin/python3
"""Velocity profile through the axis of a straight circular pipe against Hagen-Poiseuille.

Runs `build/rbcflow run` on the D = 20.4, mu = 0.1 pipe of the test suite (or reads an existing
output folder with --from), and draws u_x(y) at x = nx/2 with the exact parabola of the nominal
radius R and the parabola with the fitted hydraulic radius from summary.json. Writes
docs/figures/pipe-profile-d20.4.png and keeps the small outputs in docs/figures/data/pipe-d20.4/.

    scripts/plot_pipe_profile.py            # run (about 10 s) and plot
    scripts/plot_pipe_profile.py --from DIR # plot an existing run
"""
import argparse
import csv
import json
import shutil
import subprocess
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CASE = """[lattice]
nx = 4
ny = 26
nz = 26
[fluid]
viscosity_outer = 0.1
pressure_drop = 4e-5
[boundary]
y = "wall"
z = "wall"
[pipe]
diameter = 20.4
[run]
steps = 8000
output_every = 500
snapshot_every = 0
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--from", dest="source", help="an existing output folder")
    ap.add_argument("--out", default=str(ROOT / "docs/figures/pipe-profile-d20.4.png"))
    args = ap.parse_args()
    data = ROOT / "docs/figures/data/pipe-d20.4"
    if args.source:
        run = Path(args.source)
    else:
        tmp = Path(tempfile.mkdtemp())
        (tmp / "case.toml").write_text(CASE)
        run = tmp / "out"
        subprocess.run([str(ROOT / "build/rbcflow"), "run", str(tmp / "case.toml"), "--out",
                        str(run), "--quiet"], check=True)
    data.mkdir(parents=True, exist_ok=True)
    for name in ("case.toml", "summary.json", "profile_y.csv"):
        if (run / name).resolve() != (data / name).resolve():
            shutil.copy(run / name, data / name)

    s = json.loads((data / "summary.json").read_text())
    rows = list(csv.DictReader(open(data / "profile_y.csv")))
    y = [float(r["y"]) for r in rows]
    u = [float(r["ux"]) for r in rows]
    cy, R = 12.5, 10.2
    G = s["pressure_gradient"]
    mu = 0.1
    Reff = s["hydraulic_radius"]
    fine = [cy - R + i * 2 * R / 400 for i in range(401)]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(fine, [G / (4 * mu) * (R * R - (t - cy) ** 2) for t in fine], "k--",
            label=f"Hagen-Poiseuille, R = {R}")
    ax.plot(fine, [max(0.0, G / (4 * mu) * (Reff * Reff - (t - cy) ** 2)) for t in fine], "C1-",
            label=f"same curvature, fitted R = {Reff:.3f}")
    ax.plot(y, u, "C0o", ms=4, label="rbcflow, u_x through the axis")
    for w in (cy - R, cy + R):
        ax.axvline(w, color="0.6", lw=0.8)
    ax.set_xlabel("y (lattice units)")
    ax.set_ylabel("u_x")
    ax.set_title(f"Circular pipe D = 20.4, mu = 0.1, wall slip {100 * s['wall_slip']:.2f} %")
    ax.legend(fontsize=8, loc="lower center")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
