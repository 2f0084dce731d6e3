#!/usr/bin/python3
"""Plot one cell's run: deformation index and axial velocity against t*, and its shape.

Reads an output folder of `rbcflow run` (timeseries.csv, summary.json, case.toml and the
cell_NNNNNNNN.vtp snapshots) and writes a PNG with
  * Gamma = 2 Dx / (Dy + Dz) against t* (model.md §6),
  * the axial velocity u / U_max against t*,
  * the cell cut by the plane z = its centroid's z at a few snapshots (before, inside and after a
    constriction when there is one), drawn over the pipe wall of Eq. 26.
Usage (from the repository root):

    scripts/plot_cell.py out/default --out docs/figures/default-case.png
"""
import argparse
import csv
import json
import math
import sys
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from plot_mesh import read_vtp  # noqa: E402


def pipe_size(pipe, x):
    """D(x) of Eq. 26 (or the side of a square pipe)."""
    d = pipe["diameter"]
    k = pipe.get("constriction")
    if not k or not (k["start"] <= x <= k["start"] + 2 * k["half_length"]):
        return d
    c = math.cos(math.pi * (x - k["start"]) / k["half_length"])
    return 0.5 * d * (1 + c) + 0.5 * k["min_diameter"] * (1 - c)


def section(points, triangles, z0):
    """Segments (x, y) of the surface cut by the plane z = z0."""
    segments = []
    for tri in triangles:
        p = points[tri]
        cut = []
        for i in range(3):
            a, b = p[i], p[(i + 1) % 3]
            if (a[2] < z0) != (b[2] < z0):
                t = (z0 - a[2]) / (b[2] - a[2])
                cut.append(a + t * (b - a))
        if len(cut) == 2:
            segments.append(((cut[0][0], cut[1][0]), (cut[0][1], cut[1][1])))
    return segments


def draw_wall(ax, pipe, nx):
    """The pipe's wall in the plane through its axis (Eq. 26), grey."""
    cy = pipe["center"][0]
    xs = np.linspace(0, nx, 400)
    half = np.array([0.5 * pipe_size(pipe, x) for x in xs])
    ax.plot(xs, cy + half, color="0.5", lw=1.5)
    ax.plot(xs, cy - half, color="0.5", lw=1.5)


def draw_sections(ax, snapshots, chosen, label):
    """The chosen (step, x) of the snapshots (step, x, points, triangles) cut by the plane z =
    their centroid's z, one colour each; label(step) names one in the legend."""
    colours = plt.cm.viridis(np.linspace(0, 0.9, max(1, len(chosen))))
    by_step = {s[0]: s for s in snapshots}
    for colour, (step, _) in zip(colours, chosen):
        _, _, points, triangles = by_step[step]
        for xx, yy in section(points, triangles, points[:, 2].mean()):
            ax.plot(xx, yy, "-", color=colour, lw=1.2)
        ax.plot([], [], "-", color=colour, label=label(step))


def pick_snapshots(snapshots, constriction, count=4):
    """A few snapshots spread over the run; with a constriction, the ones nearest to entering,
    inside and leaving it, and the last."""
    if not snapshots:
        return []
    if not constriction:
        idx = np.linspace(0, len(snapshots) - 1, min(count, len(snapshots))).round().astype(int)
        return [snapshots[i] for i in sorted(set(idx))]
    lo = constriction["start"]
    hi = lo + 2 * constriction["half_length"]
    targets = [snapshots[0][1], lo, 0.5 * (lo + hi), hi + 0.5 * (hi - lo)]
    chosen = []
    for t in targets:
        best = min(snapshots, key=lambda s: abs(s[1] - t))
        if best not in chosen:
            chosen.append(best)
    if snapshots[-1] not in chosen:
        chosen.append(snapshots[-1])
    return sorted(chosen)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", help="an output folder of rbcflow run")
    p.add_argument("--out", help="the PNG (default: RUN/cell.png)")
    p.add_argument("--cell", type=int, default=0)
    args = p.parse_args()
    run = Path(args.run)
    out = Path(args.out) if args.out else run / "cell.png"

    summary = json.loads((run / "summary.json").read_text())
    case = tomllib.loads((run / "case.toml").read_text())
    with open(run / "timeseries.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    k = "cell%d_" % args.cell
    if not rows or k + "gamma" not in rows[0]:
        raise SystemExit("%s: no cell %d in timeseries.csv" % (run, args.cell))
    t = np.array([float(r["t_star"]) for r in rows])
    gamma = np.array([float(r[k + "gamma"]) for r in rows])
    ux = np.array([float(r[k + "ux"]) for r in rows])
    u_max = summary["u_max_poiseuille"]

    pipe = case.get("pipe")
    constriction = pipe.get("constriction") if pipe else None
    snapshots = []
    for f in sorted(run.glob("cell_*.vtp")):
        step = int(f.stem.split("_")[1])
        points, triangles = read_vtp(f)
        snapshots.append((step, float(points[:, 0].mean()), points, triangles))
    chosen = pick_snapshots([s[:2] for s in snapshots], constriction)

    fig = plt.figure(figsize=(11, 7.5))
    ax = fig.add_subplot(2, 2, 1)
    ax.plot(t, gamma, "k-")
    ax.set_xlabel("t* = m U_max / D0")
    ax.set_ylabel("Γ = 2 Dx / (Dy + Dz)")
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(2, 2, 2)
    ax.plot(t[1:], ux[1:] / u_max, "k-")
    ax.set_xlabel("t* = m U_max / D0")
    ax.set_ylabel("u / U_max (axial velocity of the centroid)")
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(2, 1, 2)
    nx = case["lattice"]["nx"]
    if pipe:
        draw_wall(ax, pipe, nx)
    draw_sections(ax, snapshots, chosen, lambda step: "t* = %.2f (step %d)" % (
        step * u_max / summary["t_star_length"], step))
    ax.set_aspect("equal")
    ax.set_xlim(0, nx)
    ax.set_xlabel("x (lattice units)")
    ax.set_ylabel("y")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("the cell cut by the plane z = its centroid's z; grey: the pipe wall", fontsize=10)

    title = "%s: Γ max %.3f, final %.3f; u max %.3f U_max" % (
        run.name, summary["cells"][args.cell]["max_gamma"],
        summary["cells"][args.cell]["final_gamma"],
        summary["cells"][args.cell]["max_ux"] / u_max)
    if summary.get("similarity_factor", 1.0) != 1.0:
        title += " (similarity factor %g)" % summary["similarity_factor"]
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print("wrote", out)


if __name__ == "__main__":
    main()
