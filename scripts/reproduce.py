#!/usr/bin/python3
"""Reproduce the paper's studies (Section 4.2): run them with `rbcflow sweep` and draw the figures.

One command per study; each runs its sweep (runs completed before are skipped), then writes its
figures under docs/figures/ and its small outputs (sweep.csv, every run's timeseries.csv and
summary.json) under docs/figures/data/STUDY/:

    scripts/reproduce.py pipes    # Figs. 10, 11: the circular and the square constricted pipe
    scripts/reproduce.py length   # Fig. 12: the constriction's length, 0.455 <= Ls/D0 <= 1.36
    scripts/reproduce.py size     # Figs. 13, 14: its size, 0.625 <= Dmin/D0 <= 1.13, with fits
    scripts/reproduce.py length-volume  # controls: Fig. 12 with the cell's volume held
    scripts/reproduce.py size-volume    #           Figs. 13, 14 with the cell's volume held
    scripts/reproduce.py grid     # the paper's check on a 1.25 x finer grid: the circular
                                  # constricted and the straight pipe (after pipes, terminal)
    scripts/reproduce.py straight # Fig. 6: the cell becoming a parachute in the straight pipe
    scripts/reproduce.py terminal # Fig. 8: Gamma against the terminal velocity (mm/s), 5 drives
    scripts/reproduce.py similarity  # s = 5 against s = 20 where Re is largest (after pipes, terminal)
    scripts/reproduce.py bending  # control of Fig. 8: the drives again with a bending modulus
    scripts/reproduce.py length-flow  # control of Fig. 12: the flow rate held, not the drop
                                      # (after length)
    scripts/reproduce.py all      # every study above
    scripts/reproduce.py paper --jobs 1  # the circular case at the paper's resolution against
                                         # half of it (after pipes; 3-4 h, not in all)

The runs use cases/half-constricted-circular.toml (the paper's pipe at half resolution, its
dimensionless groups, similarity factor 20; docs/reproduction.md says why this is safe).
--plot-only draws from runs already in --out. Prints the numbers docs/reproduction.md quotes.
"""
import argparse
import csv
import json
import math
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from plot_cell import draw_sections, draw_wall, pick_snapshots  # noqa: E402
from plot_mesh import read_vtp  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "cases" / "half-constricted-circular.toml"
D0 = 11.0  # the case's cell diameter (half the paper's 22)

STUDIES = {
    "pipes": {"param": "pipe.shape=circular,square", "sets": [], "steps": None,
              "label": lambda v: v + " pipe"},
    "length": {"param": "pipe.constriction.half_length=5.0,8.25,11.55,14.96",
               "sets": ["pipe.constriction.min_diameter=11.0"], "steps": 36000,
               "label": lambda v: "Ls/D0 = %.3g" % (float(v) / D0)},
    "size": {"param": "pipe.constriction.min_diameter=6.875,8.25,9.625,11.0,12.43", "sets": [],
             "steps": 34000, "label": lambda v: "Dmin/D0 = %.3g" % (float(v) / D0)},
}
# Controls of Figs. 12-14 (beyond the paper): the same runs with the cell's volume held
# (coupling.volume_correction), to see what the half-resolution cell's volume creep changes.
for _base in ("length", "size"):
    STUDIES[_base + "-volume"] = dict(
        STUDIES[_base], sets=STUDIES[_base]["sets"] + ["coupling.volume_correction=true"])


class Run:
    """One run of a sweep: its value, summary, case and time series."""

    def __init__(self, folder, value):
        self.folder = Path(folder)
        self.value = value
        self.summary = json.loads((self.folder / "summary.json").read_text())
        self.case = tomllib.loads((self.folder / "case.toml").read_text())
        with open(self.folder / "timeseries.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        self.t = np.array([float(r["t_star"]) for r in rows])
        self.gamma = np.array([float(r["cell0_gamma"]) for r in rows])
        self.u = np.array([float(r["cell0_ux"]) for r in rows]) / self.summary["u_max_poiseuille"]
        self.x = np.array([float(r["cell0_x"]) for r in rows])
        self.completed = self.summary["status"] == "completed"
        k = self.case.get("pipe", {}).get("constriction")
        # Through the constriction: the centroid past its end (the peaks are behind it).
        self.passed = bool(k) and self.x.max() > k["start"] + 2 * k["half_length"]
        # The first passage: before the cell comes round the periodic box to the constriction again.
        lap = (k["start"] if k else 0.0) + self.case["lattice"]["nx"]
        self.first = self.x < lap
        s = self.summary["similarity_factor"]
        # The Re of the case itself: the run's is s times larger (similarity scaling).
        self.re_max = float(np.max(np.array([float(r["cell0_ux"]) for r in rows]))) * \
            self.case["cell"][0]["diameter"] / self.case["fluid"]["viscosity_inner"] / s

    def mm_s(self):
        """mm/s per unit of u/U_max ([units])."""
        return self.summary["u_max_poiseuille"] * \
            self.summary["units"]["velocity_mm_s_per_lattice_unit"]

    def re_of_run(self, mask):
        """The largest Re of the run itself (s times the case's) over the rows of mask."""
        return float(np.max(self.u[mask])) * self.summary["u_max_poiseuille"] * \
            self.case["cell"][0]["diameter"] / self.case["fluid"]["viscosity_inner"]

    def peak_gamma(self):
        """Index of the largest Gamma of the first passage."""
        return int(np.argmax(np.where(self.first, self.gamma, -np.inf)))

    def peak_u(self):
        return 1 + int(np.argmax(np.where(self.first[1:], self.u[1:], -np.inf)))

    def max_gamma(self):
        return float(self.gamma[self.peak_gamma()])

    def max_u(self):
        return float(self.u[self.peak_u()])


def run_sweep(study, args):
    spec = STUDIES[study]
    cmd = [args.rbcflow, "sweep", str(CASE), "--param", spec["param"], "--out",
           str(Path(args.out) / study), "--jobs", str(args.jobs), "--threads", str(args.threads)]
    for s in spec["sets"]:
        cmd += ["--set", s]
    if spec["steps"]:
        cmd += ["--steps", str(spec["steps"])]
    print("$", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=False)  # a failed run is reported in sweep.csv; draw the others


def load(study, args):
    folder = Path(args.out) / study
    with open(folder / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return [Run(folder / r["folder"], r["value"]) for r in rows
            if (folder / r["folder"] / "summary.json").exists()]


def snapshots(folder, move_x):
    """The cell snapshots of a run as (step, centroid x, points, triangles), each cell's x
    coordinates replaced by move_x(x) (to unwrap the periodic box or to centre the cells)."""
    snaps = []
    for f in sorted(Path(folder).glob("cell_*.vtp")):
        points, triangles = read_vtp(f)
        points = points.copy()
        points[:, 0] = move_x(points[:, 0])
        snaps.append((int(f.stem.split("_")[1]), float(points[:, 0].mean()), points, triangles))
    return snaps


def into_box(nx):
    """A move_x for snapshots: the vertices' x is unwrapped; the cell back into the box."""
    return lambda x: x - nx * math.floor(x.mean() / nx)


def keep_run(folder, dest, prefix=""):
    """A run's small outputs (timeseries.csv, summary.json; not the snapshots) kept in the
    repository as dest/PREFIXtimeseries.csv and dest/PREFIXsummary.json."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("timeseries.csv", "summary.json"):
        shutil.copy(Path(folder) / name, dest / (prefix + name))


def keep_data(study, runs, args):
    """The small outputs of a sweep, kept in the repository."""
    dest = Path(args.figures) / "data" / study
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy(Path(args.out) / study / "sweep.csv", dest / "sweep.csv")
    for r in runs:
        keep_run(r.folder, dest, r.folder.name + ".")


def finish(fig, axes, xlabel, title, path):
    """Labels, grids and legends of a row of panels; the PNG written."""
    for ax in axes:
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print("wrote", path)


def histories(study, runs, path, title):
    """Gamma(t*) and u/U_max(t*) of every run of a study, side by side (Figs. 11, 12, 13)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = plt.cm.viridis(np.linspace(0, 0.85, len(runs)))
    for colour, r in zip(colours, runs):
        label = STUDIES[study]["label"](r.value) + (
            "" if r.completed else " (stopped at t* = %.1f)" % r.t[-1])
        axes[0].plot(r.t, r.gamma, "-", color=colour, label=label)
        axes[1].plot(r.t[1:], r.u[1:], "-", color=colour, label=label)
    axes[0].set_ylabel("Γ = 2 Dx / (Dy + Dz)")
    axes[1].set_ylabel("u / U_max (axial velocity of the centroid)")
    finish(fig, axes, "t* = m U_max / D0", title, path)


def cross_sections(runs, path, title):
    """The cell cut by the plane z = its centroid's z at a few t*, over the wall (Fig. 10)."""
    fig, axes = plt.subplots(len(runs), 1, figsize=(11, 3.2 * len(runs)), squeeze=False)
    for ax, r in zip(axes[:, 0], runs):
        pipe = r.case["pipe"]
        nx = r.case["lattice"]["nx"]
        u_max, length = r.summary["u_max_poiseuille"], r.summary["t_star_length"]
        snaps = snapshots(r.folder, into_box(nx))
        chosen = pick_snapshots([s[:2] for s in snaps], pipe.get("constriction"))
        draw_wall(ax, pipe, nx)
        draw_sections(ax, snaps, chosen, lambda step: "t* = %.2f" % (step * u_max / length))
        ax.set_aspect("equal")
        ax.set_xlim(0, nx)
        ax.set_ylabel("y")
        ax.set_title(STUDIES["pipes"]["label"](r.value), fontsize=10)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("x (lattice units of the half-resolution case)")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print("wrote", path)


def r_squared(y, fitted):
    """The coefficient of determination of a fit: 1 - residual / total sum of squares."""
    y, fitted = np.asarray(y), np.asarray(fitted)
    return float(1 - np.sum((y - fitted) ** 2) / np.sum((y - y.mean()) ** 2))


def fits(runs, path, note="half resolution, similarity factor 20"):
    """Fig. 14: the largest Gamma against Dmin/D0 with a linear fit, the largest axial velocity
    with an exponential fit, and their R^2: of every run that got through the constriction (a run
    stopped later, by the volume check, has its peaks behind it)."""
    done = [r for r in runs if r.passed]
    x = np.array([float(r.value) / D0 for r in done])
    g = np.array([r.max_gamma() for r in done])
    u = np.array([r.max_u() for r in done])
    a, b = np.polyfit(x, g, 1)
    r2_g = r_squared(g, a * x + b)
    c, d = np.polyfit(x, np.log(u), 1)  # u = exp(d) exp(c x)
    r2_u = r_squared(u, np.exp(d + c * x))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    xf = np.linspace(x.min(), x.max(), 100)
    axes[0].plot(x, g, "ko")
    axes[0].plot(xf, a * xf + b, "k--", label="Γmax = %.3f Dmin/D0 + %.3f, R² = %.3f" % (a, b, r2_g))
    axes[0].set_ylabel("largest Γ")
    axes[1].plot(x, u, "ko")
    axes[1].plot(xf, np.exp(d + c * xf), "k--",
                 label="u_max/U_max = %.3g exp(%.3f Dmin/D0), R² = %.3f" % (math.exp(d), c, r2_u))
    axes[1].set_ylabel("largest u / U_max")
    finish(fig, axes, "Dmin / D0", "Fig. 14: the largest deformation and speed against the "
           "constriction's size (%s)" % note, path)
    print("  fit: Gamma_max = %.4f x + %.4f (R^2 %.4f); u_max/U_max = %.4g exp(%.4f x) (R^2 %.4f)"
          % (a, b, r2_g, math.exp(d), c, r2_u))


STRAIGHT = ROOT / "cases" / "straight-pipe-0.8.toml"


# Fig. 6 is at Re = 0.10 in the paper: the drive of the terminal study that gives it here.
STRAIGHT_FIG6_DRIVE = 1.4


def straight(args, figures):
    """Fig. 6: the cell in the straight pipe (cases/straight-pipe-0.8.toml at STRAIGHT_FIG6_DRIVE
    times its pressure drop, the run of the terminal study) cut by the plane through the axis at
    a few t*, and its Gamma(t*) and u(t*) (u also in mm/s, [units])."""
    folder = terminal_runs(args, [STRAIGHT_FIG6_DRIVE])[0].folder
    r = Run(folder, "straight")
    keep_run(folder, Path(args.figures) / "data" / "straight")
    nx, pipe = r.case["lattice"]["nx"], r.case["pipe"]
    u_max, length = r.summary["u_max_poiseuille"], r.summary["t_star_length"]
    snaps = snapshots(folder, into_box(nx))
    chosen = pick_snapshots([s[:2] for s in snaps], None, count=5)
    fig = plt.figure(figsize=(11, 7))
    ax = fig.add_subplot(2, 1, 1)
    draw_wall(ax, pipe, nx)
    draw_sections(ax, snaps, chosen, lambda step: "t* = %.2f" % (step * u_max / length))
    ax.set_aspect("equal")
    ax.set_xlim(0, nx)
    ax.set_xlabel("x (lattice units, 0.8 of the paper's resolution)")
    ax.set_ylabel("y")
    ax.legend(fontsize=8, loc="upper right")
    units = r.summary.get("units", {})
    axes = [fig.add_subplot(2, 2, 3), fig.add_subplot(2, 2, 4)]
    axes[0].plot(r.t, r.gamma, "k-", label="Γ")
    axes[0].set_ylabel("Γ = 2 Dx / (Dy + Dz)")
    axes[1].plot(r.t[1:], r.u[1:] * u_max * units.get("velocity_mm_s_per_lattice_unit", 0.0),
                 "k-", label="u (mm/s, D~0 = 8 µm, plasma 1.2 mPa s)")
    axes[1].set_ylabel("axial velocity of the centroid, mm/s")
    finish(fig, axes, "t* = m U_max / D0", "Fig. 6: the cell in the straight pipe, D0/D = 0.86, "
           "Re = %.3g (similarity factor 20)" % r.re_max, figures / "fig06-straight-shapes.png")
    print("straight: Gamma %.4f -> %.4f at t* %.2f, u/U_max %.4f, u %.4g mm/s, Re %.3g, volume %+.4f"
          % (r.gamma[0], r.gamma[-1], r.t[-1], r.u[-1],
             r.u[-1] * u_max * units.get("velocity_mm_s_per_lattice_unit", 0.0), r.re_max,
             r.summary["cells"][0]["volume_drift"]))


# Fig. 8: the straight pipe at five pressure drops, Re of the case 0.04 ... 0.13 (the paper's
# range; the base drive of cases/straight-pipe-0.8.toml gives 0.05), each run to at least the same
# t* (its steps from its U_max), with the volume correction (the cell loses 5 % of its volume by
# t* = 1 without it). Run as separate `rbcflow run`s because the step counts differ; a run that
# stopped short of them (an earlier, shorter study) is continued from its checkpoint. A run whose
# Gamma still changes by more than TERMINAL_STEADY over its last TERMINAL_T_STAR_MORE t* is not
# at its terminal state: it is continued by TERMINAL_T_STAR_MORE at a time, up to
# TERMINAL_T_STAR_MAX. (Over 4 t*, not 1: Gamma falls in steps, with plateaus of 1-2 t*.)
TERMINAL_DRIVES = [0.6, 0.8, 1.4, 2.0, 2.6]  # times the case's pressure drop
TERMINAL_T_STAR = 12.0
TERMINAL_T_STAR_MORE = 4.0
TERMINAL_T_STAR_MAX = 24.0
TERMINAL_STEADY = 0.02  # relative change of Gamma over the last TERMINAL_T_STAR_MORE


def change_over_last(t, x, span=1.0):
    """Mean of x over the last 0.5 t* against its mean over the half t* span earlier, - 1."""
    last = t >= t[-1] - 0.5
    prev = (t >= t[-1] - span - 0.5) & (t < t[-1] - span)
    return float(np.mean(x[last])) / float(np.mean(x[prev])) - 1


def straight_steps(f, t_star):
    """Steps of cases/straight-pipe-0.8.toml at f times its drive to t_star (at the
    Hagen-Poiseuille U_max), a multiple of 250."""
    case = tomllib.loads(STRAIGHT.read_text())
    fl, pipe, cell = case["fluid"], case["pipe"], case["cell"][0]
    u_max = case["similarity"]["factor"] * f * fl["pressure_drop"] / case["lattice"]["nx"] * (
        pipe["diameter"] / 2) ** 2 / (4 * fl["viscosity_outer"])
    return 250 * math.ceil(t_star * cell["diameter"] / u_max / 250)


def terminal_runs(args, drives):
    """Runs (or continues) the straight-pipe case at each drive to TERMINAL_T_STAR and on until
    Gamma is steady (or TERMINAL_T_STAR_MAX), --jobs at once; returns the Run of each drive that
    has a summary."""
    case = tomllib.loads(STRAIGHT.read_text())
    base = case["fluid"]["pressure_drop"]

    def command(folder, f):  # None: the run has reached its terminal state
        summary = folder / "summary.json"
        if not summary.exists():
            n = straight_steps(f, TERMINAL_T_STAR)
            return [args.rbcflow, "run", str(STRAIGHT), "--out", str(folder), "--quiet",
                    "--threads", threads, "--set", "fluid.pressure_drop=%.6g" % (f * base),
                    "--set", "run.steps=%d" % n,
                    "--set", "run.snapshot_every=%d" % (250 * math.ceil(n / 12 / 250)),
                    "--set", "coupling.volume_correction=true"]
        done = json.loads(summary.read_text())["steps_done"]
        t_star = TERMINAL_T_STAR
        while done >= straight_steps(f, t_star):
            r = Run(folder, "%g" % f)
            if (abs(change_over_last(r.t, r.gamma, TERMINAL_T_STAR_MORE)) <= TERMINAL_STEADY
                    or t_star + TERMINAL_T_STAR_MORE > TERMINAL_T_STAR_MAX):
                return None
            t_star += TERMINAL_T_STAR_MORE
        return [args.rbcflow, "run", "--restart", str(folder / "checkpoint.bin"), "--steps",
                str(straight_steps(f, t_star)), "--out", str(folder), "--quiet", "--threads", threads]

    folders = [Path(args.out) / "terminal" / ("drive=%g" % f) for f in drives]
    threads = str(max(1, (args.threads or 2) // args.jobs))
    running, failed = {}, set()  # folder -> process; a run is looked at again when it ends
    while not args.plot_only:
        for folder, f in zip(folders, drives):
            if folder in running or folder in failed or len(running) >= args.jobs:
                continue
            todo = command(folder, f)
            if todo:
                print("$", " ".join(todo), flush=True)
                running[folder] = subprocess.Popen(todo)
        if not running:
            break
        time.sleep(1)
        for folder in [k for k, q in running.items() if q.poll() is not None]:
            if running.pop(folder).returncode != 0:
                print("run in %s failed; not continued" % folder, flush=True)
                failed.add(folder)
    return [Run(folder, "%g" % f) for folder, f in zip(folders, drives)
            if (folder / "summary.json").exists()]


def terminal(args, figures):
    """Fig. 8: Gamma at the end of each run against the terminal axial velocity in mm/s; beside
    it Gamma(t*) and u(t*) of each run, to show how steady the end is."""
    case = tomllib.loads(STRAIGHT.read_text())
    fl, cell = case["fluid"], case["cell"][0]
    s = case["similarity"]["factor"]
    runs = terminal_runs(args, TERMINAL_DRIVES)
    dest = Path(args.figures) / "data" / "terminal"
    dest.mkdir(parents=True, exist_ok=True)
    rows = []
    for r in runs:
        keep_run(r.folder, dest, r.folder.name + ".")
        u_max = r.summary["u_max_poiseuille"]
        last = r.t >= r.t[-1] - 0.5  # the terminal values: means over the last 0.5 t*
        u_t, g_t = float(np.mean(r.u[last])), float(np.mean(r.gamma[last]))
        at12 = (r.t >= TERMINAL_T_STAR - 0.5) & (r.t <= TERMINAL_T_STAR + 1e-6)  # every run's t*
        rows.append({"drive": r.value, "status": r.summary["status"], "t_star": r.t[-1],
                     "u_t_over_u_max": u_t, "u_t_mm_s": u_t * r.mm_s(), "gamma_t": g_t,
                     "re": u_t * u_max * cell["diameter"] / fl["viscosity_inner"] / s,
                     "u_change_last_t_star": change_over_last(r.t, r.u),
                     "gamma_change_last_t_star": change_over_last(r.t, r.gamma),
                     "gamma_change_last_4_t_star": change_over_last(r.t, r.gamma,
                                                                    TERMINAL_T_STAR_MORE),
                     "volume_drift": r.summary["cells"][0]["volume_drift"],
                     "area_drift": r.summary["cells"][0]["area_drift"],
                     "u_12_mm_s": float(np.mean(r.u[at12])) * r.mm_s(),
                     "gamma_12": float(np.mean(r.gamma[at12]))})
    with open(dest / "terminal.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    axes[0].plot([q["u_t_mm_s"] for q in rows], [q["gamma_t"] for q in rows], "kD-",
                 label="this code (0.8 of the paper's grid), at each run's end")
    axes[0].plot([q["u_12_mm_s"] for q in rows], [q["gamma_12"] for q in rows], "D--",
                 color="0.6", label="the same runs at t* = %g" % TERMINAL_T_STAR)
    for q in rows:
        axes[0].annotate("Re %.3f" % q["re"], (q["u_t_mm_s"], q["gamma_t"]), fontsize=7,
                         textcoords="offset points", xytext=(4, -10))
    axes[0].set_xlabel("axial velocity of the cell Ũ, mm/s (D~0 = 8 µm, plasma 1.2 mPa s)")
    axes[0].set_ylabel("Γ (mean over the last 0.5 t*)")
    axes[0].grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper left")
    colours = plt.cm.viridis(np.linspace(0, 0.85, len(runs)))
    for colour, r, q in zip(colours, runs, rows):
        label = "Δp x %s, Re %.3f" % (r.value, q["re"])
        axes[1].plot(r.t, r.gamma, "-", color=colour, label=label)
        axes[2].plot(r.t[1:], r.u[1:], "-", color=colour, label=label)
    axes[1].set_ylabel("Γ")
    axes[2].set_ylabel("u / U_max")
    for ax in axes[1:]:
        ax.set_xlabel("t* = m U_max / D0")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 8: deformation against terminal velocity in the straight pipe, D0/D = 0.86 "
                 "(similarity factor 20, volume correction)", fontsize=11)
    fig.tight_layout()
    fig.savefig(figures / "fig08-terminal-velocity.png", dpi=110)
    plt.close(fig)
    print("wrote", figures / "fig08-terminal-velocity.png")
    print("terminal: drive, status, t*, u_t/U_max, u_t mm/s, Gamma_t, Re, change of u and Gamma "
          "over the last t*, of Gamma over the last 4 t*, volume, area, at t* = 12")
    for q in rows:
        print("  %-4s %-9s %.2f  %.4f  %.4f  %.4f  %.4f  %+.4f %+.4f %+.4f  %+.2e %+.4f  "
              "(at t* %g: %.4f mm/s, Gamma %.4f)" % (
                  tuple(q.values())[:-2] + (TERMINAL_T_STAR,) + tuple(q.values())[-2:]))


# A control of Fig. 8 (beyond the paper): drives again with a bending modulus equal to the other
# moduli. The paper's membrane has no bending energy; without it the rear of the parachute folds
# into the cell after the overshoot and Gamma keeps falling. Does it with one? Each drive to the
# t* given (the largest first and longest: it showed the steady state from t* = 9).
BENDING_RUNS = {2.6: 20.0, 2.0: 12.0, 1.4: 12.0, 0.8: 12.0, 0.6: 12.0}  # drive (times the case's) -> t*
BENDING_SECTIONS = 2.6  # the drive whose sections are drawn
BENDING_AT = 12.0  # the t* of the Gamma-U panel (every drive's bending run gets there)


def bending(args, figures):
    """Gamma(t*) and u/U_max(t*) of each drive without and with bending, and the sections of one
    drive's cell at four times, without and with."""
    case = tomllib.loads(STRAIGHT.read_text())
    out = Path(args.out)
    plain, bent = {}, {}
    variants = []
    for f, t_star in BENDING_RUNS.items():
        plain[f] = Run(out / "terminal" / ("drive=%g" % f), "no bending (the paper's)")
        variants.append((out / "bending" / ("drive=%g" % f), STRAIGHT, [
            "fluid.pressure_drop=%.6g" % (f * case["fluid"]["pressure_drop"]),
            "cell.0.bending_modulus=%.6g" % case["cell"][0]["stretch_modulus"],
            "run.steps=%d" % straight_steps(f, t_star),
            "run.snapshot_every=%d" % plain[f].case["run"]["snapshot_every"],
            "run.checkpoint_every=0"]))
    run_variants(args, variants)
    dest = Path(args.figures) / "data" / "bending"
    for f, (folder, _, _) in zip(BENDING_RUNS, variants):
        bent[f] = Run(folder, "bending modulus = the others")
        keep_run(folder, dest, "drive=%g." % f)
    fig = plt.figure(figsize=(15, 7.5))
    grid = fig.add_gridspec(2, 6)
    axes = [fig.add_subplot(grid[0, 0:2]), fig.add_subplot(grid[0, 2:4])]
    colours = plt.cm.viridis(np.linspace(0.3, 0.85, len(BENDING_RUNS)))
    print("bending: drive, t*, Gamma without / with bending, u/U_max without / with, u with in mm/s")
    for colour, f in zip(colours, sorted(BENDING_RUNS)):
        end = bent[f].t[-1] + 1e-9
        for style, r, what in (("-", plain[f], "no bending"), ("--", bent[f], "bending")):
            keep = r.t <= end
            axes[0].plot(r.t[keep], r.gamma[keep], style, color=colour,
                         label="Δp x %g, %s" % (f, what))
            axes[1].plot(r.t[keep][1:], r.u[keep][1:], style, color=colour,
                         label="Δp x %g, %s" % (f, what))
        mm_s = bent[f].mm_s()
        for t in (6.0, 9.0, 10.0, 11.0, 12.0, 16.0, 20.0):
            if t <= end:
                print("  %-4g %5.1f  %.4f / %.4f  %.4f / %.4f  %.3f" % (
                    f, t, np.interp(t, plain[f].t, plain[f].gamma),
                    np.interp(t, bent[f].t, bent[f].gamma), np.interp(t, plain[f].t, plain[f].u),
                    np.interp(t, bent[f].t, bent[f].u), np.interp(t, bent[f].t, bent[f].u) * mm_s))
    axes[0].set_ylabel("Γ")
    axes[1].set_ylabel("u / U_max")
    for ax in axes:
        ax.set_xlabel("t* = m U_max / D0")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    # Fig. 8 at t* = BENDING_AT, without and with bending: the drives whose bending run got there.
    ax = fig.add_subplot(grid[0, 4:6])
    at = [f for f in sorted(BENDING_RUNS) if bent[f].t[-1] >= BENDING_AT - 1e-9]
    print("bending: Fig. 8 at t* = %g (drives that got there), Gamma and U in mm/s without / with "
          "bending, and least-squares lines Gamma = a + b U" % BENDING_AT)
    for r_of, style, what in ((plain, "o-", "no bending (the paper's)"),
                              (bent, "s--", "bending modulus = the others")):
        u_mm, g = [], []
        for f in at:
            u_mm.append(float(np.interp(BENDING_AT, r_of[f].t, r_of[f].u)) * r_of[f].mm_s())
            g.append(float(np.interp(BENDING_AT, r_of[f].t, r_of[f].gamma)))
        ax.plot(u_mm, g, style, label=what)
        if len(at) >= 2:
            b, a = np.polyfit(u_mm, g, 1)
            r2 = r_squared(g, a + b * np.array(u_mm))
            print("  %-28s U %s  Gamma %s  fit %.3f + %.4f U, R^2 %.3f" % (
                what, " ".join("%.2f" % v for v in u_mm), " ".join("%.3f" % v for v in g),
                a, b, r2))
    ax.set_xlabel("Ũ at t* = %g, mm/s" % BENDING_AT)
    ax.set_ylabel("Γ at t* = %g" % BENDING_AT)
    ax.set_title("Fig. 8 at t* = %g, without and with bending" % BENDING_AT, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    f = BENDING_SECTIONS
    end = bent[f].t[-1] + 1e-9
    for k, r in enumerate((plain[f], bent[f])):
        ax = fig.add_subplot(grid[1, 3 * k:3 * k + 3])
        snaps = [q for q in snapshots(r.folder, lambda x: x + 40.0 - x.mean())  # at x = 40
                 if q[0] * r.summary["u_max_poiseuille"] / r.summary["t_star_length"] <= end]
        n = len(snaps)
        chosen = [snaps[i][:2] for i in sorted({n // 4, n // 2, (3 * n) // 4, n - 1})]
        draw_wall(ax, r.case["pipe"], r.case["lattice"]["nx"])
        draw_sections(ax, snaps, chosen, lambda step, r=r: "t* = %.2f" % (
            step * r.summary["u_max_poiseuille"] / r.summary["t_star_length"]))
        ax.set_aspect("equal")
        ax.set_xlim(20, 60)
        ax.set_title("Δp x %g, %s, centred at x = 40" % (f, r.value), fontsize=9)
        ax.legend(fontsize=7, loc="center left")
    fig.suptitle("Fig. 8's control: the cell without and with a bending modulus", fontsize=11)
    fig.tight_layout()
    fig.savefig(figures / "fig08-bending-control.png", dpi=110)
    plt.close(fig)
    print("wrote", figures / "fig08-bending-control.png")


# A control of Fig. 12 (beyond the paper): the same lengths with the flow rate held instead of the
# pressure drop. Each run's pressure drop is the case's times Q_ref / Q, Q the flow rate of its run
# in `length` while the cell is in the wide part (LENGTH_FLOW_WINDOW; Stokes flow, Q in proportion
# to the drop) and Q_ref the shortest constriction's. The runs then carry the shortest's flow, so
# t* and u are taken in units of its U_max, the same for every run (factor: a run's own U_max over
# it), over the same steps.
LENGTH_FLOW_WINDOW = (1.0, 3.0)


def length_flow(args, figures):
    base = load("length", args)
    if not base:
        raise SystemExit("length-flow needs the runs of `scripts/reproduce.py length` first")

    def flow(r):
        with open(r.folder / "timeseries.csv", newline="") as f:
            rows = [q for q in csv.DictReader(f)
                    if LENGTH_FLOW_WINDOW[0] <= float(q["t_star"]) <= LENGTH_FLOW_WINDOW[1]]
        return float(np.mean([float(q["flow_rate"]) for q in rows]))

    q = [flow(r) for r in base]
    out = Path(args.out) / "length-flow"
    variants, folders = [], []
    print("length-flow: value, flow rate with the case's drive (t* %g-%g), drive factor" %
          LENGTH_FLOW_WINDOW)
    for r, q_r in zip(base, q):
        factor = max(q) / q_r
        print("  %-6s %.4f  %.4f" % (r.value, q_r, factor))
        if factor == 1.0:  # the reference: its run in `length` is this one
            folders.append(r.folder)
            continue
        folders.append(out / r.folder.name)
        variants.append((folders[-1], CASE, [
            "pipe.constriction.half_length=%s" % r.value] + STUDIES["length"]["sets"] + [
            "fluid.pressure_drop=%.6g" % (factor * r.case["fluid"]["pressure_drop"]),
            "run.steps=%d" % STUDIES["length"]["steps"]]))
    run_variants(args, variants)
    runs = [Run(folder, r.value) for folder, r in zip(folders, base)]
    u_ref = min(r.summary["u_max_poiseuille"] for r in runs)  # the shortest's: the least drive
    dest = Path(args.figures) / "data" / "length-flow"
    for r in runs:
        keep_run(r.folder, dest, r.folder.name + ".")
        factor = r.summary["u_max_poiseuille"] / u_ref
        r.t, r.u = r.t / factor, r.u * factor  # in units of the shortest's U_max
    report("length-flow (t* and u in units of the shortest constriction's U_max)", runs)
    histories("length", runs, figures / "fig12-length-flow-held.png",
              "Fig. 12's control: the flow rate held instead of the pressure drop "
              "(t* and u in units of the shortest constriction's U_max)")


def run_variants(args, variants):
    """Runs each (folder, case, sets), --jobs at once: a run without summary.json or checkpoint
    from the start, one that stopped short of the run.steps in sets (a shorter study, an
    interrupted run) or was killed before its summary continued from its checkpoint."""
    threads = str(max(1, (args.threads or 2) // max(1, min(args.jobs, len(variants)))))
    pending = []
    for folder, case, sets in variants:
        if args.plot_only:
            continue
        steps = [int(q.split("=", 1)[1]) for q in sets if q.startswith("run.steps=")]
        restart = [args.rbcflow, "run", "--restart", str(folder / "checkpoint.bin"),
                   "--out", str(folder), "--quiet", "--threads", threads] + \
            (["--steps", str(steps[-1])] if steps else [])
        if (folder / "summary.json").exists():
            done = json.loads((folder / "summary.json").read_text())["steps_done"]
            if steps and done < steps[-1]:
                pending.append(restart)
            continue
        if (folder / "checkpoint.bin").exists():  # killed without a summary: its last checkpoint
            pending.append(restart)
            continue
        cmd = [args.rbcflow, "run", str(case), "--out", str(folder), "--quiet", "--threads",
               threads]
        for q in sets:
            cmd += ["--set", q]
        pending.append(cmd)
    running = []
    while pending or running:
        while pending and len(running) < args.jobs:
            print("$", " ".join(pending[0]), flush=True)
            running.append(subprocess.Popen(pending.pop(0)))
        time.sleep(1)
        running = [q for q in running if q.poll() is None]


def compare_runs(name, pairs, dest, path, title):
    """Each (case, reference Run, other Run): Gamma(t*) and u/U_max(t*) overlaid, one
    row of panels a case; the other run's outputs kept in dest as CASE-NAME.*; printed: the
    largest differences from t* = 0.3 and from t* = 1 (the other run interpolated to the
    reference's rows; the flow's start-up takes as many steps at any s, so more t* at a larger s)
    and the largest values with their t*."""
    dest.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(pairs), 2, figsize=(11, 3.6 * len(pairs)), squeeze=False)
    print("%s: case, rows compared (to t*), largest difference of Gamma and of u/U_max from "
          "t* = 0.3 and from t* = 1, largest Gamma (t*) reference / other, largest u/U_max (t*) "
          "reference / other, Re of the run" % name)
    for (case, ref, other), ax in zip(pairs, axes):
        keep_run(other.folder, dest, "%s-%s." % (case, name))
        end = other.t[-1]  # compared up to the other run's end
        keep = ref.t <= end + 1e-9
        t, late = ref.t[keep], ref.t[keep] >= 0.3
        diff, diff1 = {}, {}
        for k, (label, mine, theirs) in enumerate([("Γ", ref.gamma, other.gamma),
                                                   ("u / U_max", ref.u, other.u)]):
            rel = np.abs(np.interp(t, other.t, theirs) / np.where(t > 0, mine[keep], 1) - 1)
            diff[label], diff1[label] = np.max(rel[late]), np.max(rel[t >= 1.0])
            ax[k].plot(t, mine[keep], "k-", label=ref.value)
            ax[k].plot(other.t, theirs, "r--", label=other.value)
            ax[k].set_ylabel(label)
            ax[k].set_title("%s: largest difference from t* = 0.3 %.2f %%, from t* = 1 %.2f %%"
                            % (case, 100 * diff[label], 100 * diff1[label]), fontsize=9)
        ig, jg = int(np.argmax(ref.gamma[keep])), int(np.argmax(other.gamma))
        iu, ju = 1 + int(np.argmax(ref.u[keep][1:])), 1 + int(np.argmax(other.u[1:]))
        print("  %-8s %d (%.2f)  %.2f %%  %.2f %%, %.2f %%  %.2f %%  %.4f (%.2f) / %.4f (%.2f)  "
              "%.4f (%.2f) / %.4f (%.2f)  Re %.3g / %.3g" % (
                  case, int(np.sum(keep)), end, 100 * diff["Γ"], 100 * diff["u / U_max"],
                  100 * diff1["Γ"], 100 * diff1["u / U_max"],
                  ref.gamma[ig], ref.t[ig], other.gamma[jg], other.t[jg], ref.u[iu], ref.t[iu],
                  other.u[ju], other.t[ju], ref.re_of_run(keep),
                  other.re_of_run(other.t >= 0)))
    finish(fig, list(axes.flat), "t* = m U_max / D0", title, path)


# The circular case on a 1.25 x finer grid: every length x 1.25, the same Re, Ca, D0/D, Dmin/D0,
# Ls/D0 and viscosities (U x 0.8 at D0 x 1.25: the pressure drop x 0.64, the moduli x 1.25) and
# the same t* (steps x 1.5625).
FINE = ["lattice.nx=65", "lattice.ny=40", "lattice.nz=40", "pipe.diameter=31.0",
        "pipe.constriction.start=25.0", "pipe.constriction.half_length=6.25",
        "pipe.constriction.min_diameter=12.0", "cell.0.diameter=13.75",
        "cell.0.center=[6.5625,19.5,19.5]", "fluid.pressure_drop=5.578e-5",
        "cell.0.stretch_modulus=5.7e-5", "cell.0.local_area_modulus=5.7e-5",
        "cell.0.global_area_modulus=5.7e-5", "cell.0.volume_modulus=5.7e-5",
        "cell.0.bending_modulus=5.7e-5", "run.steps=34400", "run.output_every=160",
        "run.snapshot_every=3200"]
# The straight pipe of Figs. 6 and 8 at Fig. 6's drive on the paper's own grid, 1.25 x finer than
# cases/straight-pipe-0.8.toml's, the same way (every length x 1.25, the pressure drop x 0.64, the
# moduli x 1.25), to t* = GRID_STRAIGHT_T_STAR (the disk becoming a parachute: 32 min on one
# thread here; to t* = 12 it would take 4 x as long).
GRID_STRAIGHT_T_STAR = 3.0


def fine_straight(ref):
    """The --set list of the straight pipe's finer run, from its run on the standard grid."""
    c = ref.case
    moduli = ["stretch_modulus", "local_area_modulus", "global_area_modulus", "volume_modulus"]
    steps = 250 * math.ceil(1.5625 * GRID_STRAIGHT_T_STAR * c["cell"][0]["diameter"] /
                            ref.summary["u_max_poiseuille"] / 250)
    return (["lattice.nx=100", "lattice.ny=45", "lattice.nz=45", "pipe.diameter=37.2",
             "pipe.points_per_ring=100", "cell.0.diameter=32.0", "cell.0.center=[30.0,22.0,22.0]",
             "fluid.pressure_drop=%.6g" % (0.64 * c["fluid"]["pressure_drop"]),
             "run.steps=%d" % steps, "run.output_every=625", "run.snapshot_every=0",
             "run.checkpoint_every=0"] +
            ["cell.0.%s=%.6g" % (m, 1.25 * c["cell"][0][m]) for m in moduli])


def grid(args, figures):
    """The paper's grid check: the circular case of `pipes` against the same case on a 1.25 x
    finer grid, and the straight pipe at Fig. 6's drive against the paper's grid (1.25 x finer),
    Gamma(t*) and u/U_max(t*) overlaid, their largest values compared."""
    out = Path(args.out)
    circular = Run(out / "pipes" / "pipe.shape=circular", "standard (half the paper's)")
    straight = Run(out / "terminal" / ("drive=%g" % STRAIGHT_FIG6_DRIVE), "standard (0.8 of the paper's)")
    fine = [out / "grid" / "fine", out / "grid" / "straight-fine"]
    run_variants(args, [(fine[0], CASE, FINE), (fine[1], STRAIGHT, fine_straight(straight))])
    dest = Path(args.figures) / "data" / "grid"
    keep_run(circular.folder, dest, "standard.")
    compare_runs("fine", [("circular", circular, Run(fine[0], "1.25 x finer")),
                          ("straight", straight, Run(fine[1], "1.25 x finer (the paper's)"))],
                 dest, figures / "grid-check.png",
                 "Grid check: the circular constricted pipe and the straight pipe (Fig. 6's drive)"
                 " on the standard grid and on a 1.25 x finer one")


# The similarity factor checked where the runs' Re is largest, beyond the 0.52 that the test
# app.similarity_factor_20_is_sound covers: the circular constricted pipe of Figs. 10-11 (Re of
# the run up to 1.35, in the throat) and the straight pipe at Fig. 8's largest drive (up to 3.0 by
# t* = 3), each run again at s = SIMILARITY_S over the same t* as its run at s = 20 (20 / s times
# the steps, its rows 20 / s times as far apart: the same t* row by row).
SIMILARITY_S = 5.0
SIMILARITY_CHECKS = [  # name, case, --set, the s = 20 run, compared up to t* (None: all of it)
    ("circular", CASE, [], Path("pipes") / "pipe.shape=circular", None),
    ("straight", STRAIGHT, ["fluid.pressure_drop=%.6g" % (
        TERMINAL_DRIVES[-1] * tomllib.loads(STRAIGHT.read_text())["fluid"]["pressure_drop"])],
     Path("terminal") / ("drive=%g" % TERMINAL_DRIVES[-1]), 3.0),
]


def similarity(args, figures):
    """Gamma(t*) and u/U_max(t*) at s = 5 against s = 20, from t* = 0.3 (before it the flow's
    viscous start-up differs: it takes the same steps at any s)."""
    variants, pairs = [], []
    for name, case, sets, base, t_end in SIMILARITY_CHECKS:
        ref = Run(Path(args.out) / base, "s = 20")
        ratio = ref.summary["similarity_factor"] / SIMILARITY_S
        every = ref.case["run"]["output_every"]
        rows = len(ref.t) if t_end is None else int(np.argmax(ref.t >= t_end)) + 1
        folder = Path(args.out) / "similarity" / name
        variants.append((folder, case, sets + [
            "similarity.factor=%g" % SIMILARITY_S,
            "run.steps=%d" % round(ratio * every * (rows - 1)),
            "run.output_every=%d" % round(ratio * every), "run.snapshot_every=0",
            "run.checkpoint_every=0"]))
        pairs.append((name, ref, folder))
    run_variants(args, variants)
    compare_runs("s5", [(name, ref, Run(folder, "s = %g" % SIMILARITY_S))
                        for name, ref, folder in pairs],
                 Path(args.figures) / "data" / "similarity", figures / "similarity-checks.png",
                 "The similarity factor: each case at s = 20 and at s = %g (the same Ca)"
                 % SIMILARITY_S)


# The paper's circular case at its own resolution, as cases/paper-constricted-circular.toml gives
# it (105 x 56 x 56, D0 = 22, s = 1, neither bending nor flux correction), against the
# half-resolution run of `pipes` (s = 20, with both): its 1.4e6 steps take 2.3-3 h on two threads
# here (docs/reproduction.md), so `all` leaves it out; run it with --jobs 1 (after `pipes`), or
# stop it and continue it (the same command continues from its checkpoint).
PAPER_CASE = ROOT / "cases" / "paper-constricted-circular.toml"


def paper(args, figures):
    """Gamma(t*) and u/U_max(t*) of the paper's case at its resolution against the half
    resolution's, up to the paper run's last row."""
    ref = Run(Path(args.out) / "pipes" / "pipe.shape=circular", "half resolution, s = 20")
    folder = Path(args.out) / "paper" / "circular"
    steps = tomllib.loads(PAPER_CASE.read_text())["run"]["steps"]
    run_variants(args, [(folder, PAPER_CASE, ["run.steps=%d" % steps, "run.snapshot_every=20000",
                                              "run.checkpoint_every=20000"])])
    compare_runs("paper", [("circular", ref, Run(folder, "the paper's resolution, s = 1"))],
                 Path(args.figures) / "data" / "paper", figures / "paper-resolution.png",
                 "The circular constricted pipe at the paper's resolution (s = 1, the paper's "
                 "moduli) and at half of it (s = 20, bending, flux correction)")


def report(study, runs):
    print("%s: value, status (through the constriction), first passage: max Gamma (t*), max u/U_max (t*), "
          "final Gamma, Re of the case, volume drift, last t*, largest volume correction / U_max"
          % study)
    for r in runs:
        ig, iu = r.peak_gamma(), r.peak_u()
        print("  %-8s %-9s (%s) %.4f (%.2f)  %.4f (%.2f)  %.4f  %.3g  %+.4f  %.2f  %s" % (
            r.value, r.summary["status"], "yes" if r.passed else "no", r.gamma[ig], r.t[ig],
            r.u[iu], r.t[iu], r.gamma[-1], r.re_max, r.summary["cells"][0]["volume_drift"],
            r.t[-1], r.summary.get("volume_correction_max_over_u_max", "-")))


# Studies that are not sweeps, in the order "all" runs them (grid, similarity, bending and
# length-flow read the runs of the others).
EXTRA = {"straight": straight, "terminal": terminal, "grid": grid, "similarity": similarity,
         "bending": bending, "length-flow": length_flow, "paper": paper}
NOT_IN_ALL = {"paper"}  # hours on the whole machine: run on its own


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("study", choices=list(STUDIES) + list(EXTRA) + ["all"])
    p.add_argument("--out", default=str(ROOT / "out" / "reproduce"), help="the runs' folder")
    p.add_argument("--figures", default=str(ROOT / "docs" / "figures"))
    p.add_argument("--rbcflow", default=str(ROOT / "build" / "rbcflow"))
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--threads", type=int, default=0, help="of all jobs together; 0 = every core")
    p.add_argument("--plot-only", action="store_true")
    args = p.parse_args()
    figures = Path(args.figures)
    figures.mkdir(parents=True, exist_ok=True)
    every = list(STUDIES) + [e for e in EXTRA if e not in NOT_IN_ALL]
    for study in (every if args.study == "all" else [args.study]):
        if study in EXTRA:
            EXTRA[study](args, figures)
            continue
        if not args.plot_only:
            run_sweep(study, args)
        runs = load(study, args)
        keep_data(study, runs, args)
        report(study, runs)
        if study == "pipes":
            histories(study, runs, figures / "fig11-pipes.png",
                      "Fig. 11: the circular and the square constricted pipe "
                      "(half resolution, similarity factor 20)")
            cross_sections(runs, figures / "fig10-pipes-shapes.png",
                           "Fig. 10: the cell passing the constriction (cut at its centroid's z)")
        elif study == "length":
            histories(study, runs, figures / "fig12-length.png",
                      "Fig. 12: the constriction's length, Dmin/D0 = 1 "
                      "(half resolution, similarity factor 20)")
        elif study == "length-volume":
            histories(study, runs, figures / "fig12-length-volume-correction.png",
                      "Fig. 12's control: the same runs with the cell's volume held "
                      "(coupling.volume_correction)")
        elif study == "size":
            histories(study, runs, figures / "fig13-size.png",
                      "Fig. 13: the constriction's size, Ls/D0 = 0.455 "
                      "(half resolution, similarity factor 20)")
            fits(runs, figures / "fig14-size-fits.png")
        else:  # size-volume
            histories(study, runs, figures / "fig13-size-volume-correction.png",
                      "Fig. 13's control: the same runs with the cell's volume held "
                      "(coupling.volume_correction)")
            fits(runs, figures / "fig14-size-fits-volume-correction.png",
                 "control: the cell's volume held")


if __name__ == "__main__":
    main()
