#!/usr/bin/python3
"""Render a membrane mesh made by `rbcflow mesh` to a PNG (docs/figures/biconcave-n3.png).

Runs `rbcflow mesh --out` into a temporary folder, reads the VTK PolyData file it writes (raw
appended binary blocks, UInt64 sizes) and draws the triangles with matplotlib, and the mesh cut by
the plane y = 0 through the thin axis (the biconcave profile). Usage (from the repository root, after a build):

    scripts/plot_mesh.py                      # the n = 3 biconcave cell of the docs
    scripts/plot_mesh.py --shape sphere --subdivisions 2 --out /tmp/sphere.png
"""
import argparse
import json
import re
import struct
import subprocess
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def read_vtp(path):
    """Points (N x 3) and triangles (M x 3) of a .vtp file with raw appended data."""
    raw = Path(path).read_bytes()
    marker = raw.index(b'<AppendedData encoding="raw">')
    header = raw[:marker].decode()
    data = raw.index(b"_", marker) + 1

    def block(name, fmt):
        match = re.search(r'Name="%s"[^>]*offset="(\d+)"' % name, header)
        start = data + int(match.group(1))
        (size,) = struct.unpack_from("<Q", raw, start)
        return np.frombuffer(raw, dtype=fmt, count=size // 8, offset=start + 8)

    points = block("Points", "<f8").reshape(-1, 3)
    connectivity = block("connectivity", "<i8")
    offsets = block("offsets", "<i8")
    if not np.array_equal(offsets, 3 * np.arange(1, len(offsets) + 1)):
        raise ValueError("%s: not a triangle mesh" % path)
    return points, connectivity.reshape(-1, 3)


def shaded(points, triangles, light):
    """Face colours: a grey-blue lit by a distant light (Lambert, plus ambient)."""
    a, b, c = (points[triangles[:, i]] for i in range(3))
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    lit = 0.35 + 0.65 * np.clip(n @ (light / np.linalg.norm(light)), 0, 1)
    base = np.array([0.80, 0.35, 0.35])
    return np.clip(lit[:, None] * base, 0, 1)


def draw(ax, points, triangles, elev, azim):
    ax.view_init(elev=elev, azim=azim)
    ax.add_collection3d(
        Poly3DCollection(points[triangles],
                         facecolors=shaded(points, triangles, np.array([1.0, -0.6, 0.9])),
                         edgecolors="k", linewidths=0.3))
    half = 0.5 * np.max(points.max(axis=0) - points.min(axis=0))
    centre = 0.5 * (points.max(axis=0) + points.min(axis=0))
    for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        set_lim(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x / D0")
    ax.set_ylabel("y / D0")
    ax.set_zlabel("z / D0")


def section(ax, points, triangles):
    """The mesh cut by the plane y = 0: one segment per triangle that crosses it."""
    for tri in triangles:
        p = points[tri]
        y = p[:, 1]
        cut = []
        for i in range(3):
            a, b = p[i], p[(i + 1) % 3]
            if (a[1] < 0) != (b[1] < 0):
                t = a[1] / (a[1] - b[1])
                cut.append(a + t * (b - a))
        if len(cut) == 2:
            ax.plot([cut[0][0], cut[1][0]], [cut[0][2], cut[1][2]], "k-", lw=1)
        on_plane = np.abs(y) < 1e-12
        ax.plot(p[on_plane, 0], p[on_plane, 2], "o", ms=3, color=(0.8, 0.35, 0.35))
    ax.set_aspect("equal")
    ax.set_xlim(-0.55, 0.55)
    ax.set_ylim(-0.55, 0.55)
    ax.set_xlabel("x / D0 (the thin axis)")
    ax.set_ylabel("z / D0")
    ax.grid(alpha=0.3)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rbcflow", default=str(ROOT / "build" / "rbcflow"), help="the executable")
    p.add_argument("--shape", default="biconcave")
    p.add_argument("--subdivisions", type=int, default=3)
    p.add_argument("--out", default=str(ROOT / "docs" / "figures" / "biconcave-n3.png"))
    args = p.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        vtp = Path(tmp) / "mesh.vtp"
        # D0 = 1, thin axis along x (the paper's cells face the flow along the pipe axis).
        run = subprocess.run(
            [args.rbcflow, "mesh", "--shape", args.shape, "--diameter", "1", "--subdivisions",
             str(args.subdivisions), "--axis", "1,0,0", "--out", str(vtp)],
            check=True, capture_output=True, text=True)
        info = json.loads(run.stdout)
        points, triangles = read_vtp(vtp)
    if len(points) != info["vertices"] or len(triangles) != info["triangles"]:
        raise SystemExit("the .vtp file does not match the counts rbcflow printed")

    fig = plt.figure(figsize=(10, 5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    draw(ax, points, triangles, 15, -40)
    ax.set_title("the mesh", fontsize=10)
    ax = fig.add_subplot(1, 2, 2)
    section(ax, points, triangles)
    ax.set_title("cut by the plane y = 0 (dots: vertices on it)", fontsize=10)
    fig.suptitle(
        "%s, n = %d: %d vertices, %d triangles, %d edges\n"
        "V/D0³ = %.5f, A/D0² = %.5f, reduced volume %.4f"
        % (info["shape"], args.subdivisions, info["vertices"], info["triangles"], info["edges"],
           info["volume"], info["area"], info["reduced_volume"]), fontsize=11)
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
