#!/usr/bin/python3
"""Von Neumann analysis of the linearised two-phase lattice kinetic scheme (model.md §2).

Linearised about rest (p = p0 + p', u = u', one phase, constant viscosity mu), the
distribution-free update is
    p(x, t+1) = 1/3 sum_i gc_i(x - c_i),   u(x, t+1) = sum_i c_i gc_i(x - c_i),
    gc_i = E_i [3p + 3 c_i.u + 3/4 c_i S c_i] + 3 E_i c_i.V,
    S_ab = D_b u_a + D_a u_b,   V_a = mu D_b S_ab,
with D the finite difference of Eq. 15. For a Fourier mode exp(i k.x) this is a 4x4 matrix
M(k); the scheme is stable when its spectral radius is at most 1 for every k. This script
finds the largest mu for which that holds (bisection) and prints it.

With --rest-trace t the rest population also takes t tr S = 2 t D.u away (gc_1 -= t tr S; the
flux correction's exact pressure moment is t = 1/4, FluidParams::exact_pressure_moment), and
the script finds the smallest stable mu as well: with t = 1/4 long sound waves grow below
mu = 1/12 (fluid/stability.hpp). With --bulk-rule V also gets zeta grad(div u), zeta = 3 (t/3 -
mu) below t/3, as the flux correction adds it (fluid::flux_correction_bulk_viscosity): then
nothing grows down to mu = 0.001, where the search starts.

Usage: /usr/bin/python3 scripts/von_neumann.py [--n 24] [--expect 0.7285]
       /usr/bin/python3 scripts/von_neumann.py --rest-trace 0.25 [--bulk-rule] [--expect-lower 0.083333]
"""
import argparse
import numpy as np

C = np.array([
    [0, 1, 0, -1, 0, 0, 0, 1, -1, -1, 1, 1, -1, -1, 1],
    [0, 0, 1, 0, -1, 0, 0, 1, 1, -1, -1, 1, 1, -1, -1],
    [0, 0, 0, 0, 0, 1, -1, 1, 1, 1, 1, -1, -1, -1, -1]], dtype=float).T
E = np.array([2 / 9] + [1 / 9] * 6 + [1 / 72] * 8)


def radii(mu, k, rest_trace=0.0, bulk=0.0):
    """Spectral radius of M(k) for each wave vector k (K, 3); bulk: zeta of zeta grad(div u) in V."""
    phase = k @ C.T  # (K, 15): k.c_i
    D = 1j / 10 * (np.sin(phase) @ C)  # (K, 3): Eq. 15 symbol
    shift = np.exp(-1j * phase)  # value at x - c_i
    K = k.shape[0]
    # gc_i as a linear map of (p, ux, uy, uz): coefficients (K, 15, 4)
    coef = np.zeros((K, 15, 4), dtype=complex)
    coef[:, :, 0] = 3 * E
    for a in range(3):
        coef[:, :, 1 + a] += 3 * E * C[:, a]
    # 3/4 c S c with S_ab = D_b u_a + D_a u_b: c S c = 2 (c.D)(c.u)
    cD = D @ C.T  # (K, 15)
    for a in range(3):
        coef[:, :, 1 + a] += E * 0.75 * 2 * cD * C[:, a]
        coef[:, 0, 1 + a] -= rest_trace * 2 * D[:, a]  # gc_1 -= t tr S, tr S = 2 D.u
    # V_a = mu sum_b D_b (D_b u_a + D_a u_b) = mu (|D|^2 u_a + D_a (D.u)), D^2 real negative
    DD = np.sum(D * D, axis=1)  # (K,)
    for a in range(3):  # 3 E_i c_ia V_a
        for b in range(3):
            vab = mu * ((DD if a == b else 0) + D[:, a] * D[:, b]) + bulk * D[:, a] * D[:, b]
            coef[:, :, 1 + b] += 3 * E * C[:, a] * vab[:, None]
    coef *= shift[:, :, None]
    M = np.zeros((K, 4, 4), dtype=complex)
    M[:, 0, :] = coef.sum(axis=1) / 3
    for a in range(3):
        M[:, 1 + a, :] = np.einsum("ki,i->k", coef.transpose(0, 2, 1).reshape(-1, 15),
                                   C[:, a]).reshape(K, 4)
    return np.abs(np.linalg.eigvals(M)).max(axis=1)


def spectral_radius(mu, n, rest_trace=0.0, bulk=0.0):
    """Largest spectral radius over an n^3 grid of wave vectors, refined around its maximum."""
    ks = np.linspace(-np.pi, np.pi, n, endpoint=False) + np.pi / n * 0.5
    kx, ky, kz = np.meshgrid(ks, ks, ks, indexing="ij")
    k = np.stack([kx.ravel(), ky.ravel(), kz.ravel()], axis=1)
    r = radii(mu, k, rest_trace, bulk)
    best = k[np.argmax(r)]
    rmax = r.max()
    h = 2 * np.pi / n
    offsets = np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij")).reshape(3, -1).T
    while h > 1e-7:  # pattern search around the best grid point
        cand = best + h * offsets
        rc = radii(mu, cand, rest_trace, bulk)
        if rc.max() > rmax:
            rmax, best = rc.max(), cand[np.argmax(rc)]
        else:
            h /= 2
    return rmax


def bisect(stable, lo, hi):
    """The boundary between lo and hi, where stable(lo) != stable(hi)."""
    below = stable(lo)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if stable(mid) == below:
            lo = mid
        else:
            hi = mid
    return lo if below else hi


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=24, help="wave numbers per axis")
    ap.add_argument("--expect", type=float, help="exit 1 unless the bound is within 1e-3 of this")
    ap.add_argument("--rest-trace", type=float, default=0.0,
                    help="gc_1 -= t tr S (0.25: the flux correction's exact pressure moment)")
    ap.add_argument("--bulk-rule", action="store_true",
                    help="add the bulk viscosity zeta = 3 (t/3 - mu) below t/3 "
                         "(fluid::flux_correction_bulk_viscosity)")
    ap.add_argument("--expect-lower", type=float,
                    help="exit 1 unless the smallest stable viscosity is within 1e-4 of this")
    args = ap.parse_args()
    t = args.rest_trace

    def bulk(mu):
        return 3 * max(0.0, t / 3 - mu) if args.bulk_rule else 0.0

    def stable(mu):
        return spectral_radius(mu, args.n, t, bulk(mu)) <= 1 + 1e-12

    for mu in (0.001, 0.01, 0.1, 0.5, 1.0):
        print(f"mu = {mu:5.3f}: spectral radius {spectral_radius(mu, args.n, t, bulk(mu)):.12f}")
    failed = False
    if args.expect is not None or args.expect_lower is None:
        upper = bisect(stable, 0.5, 5.0)
        print(f"largest stable viscosity: {upper:.6f}")
        if args.expect is not None and abs(upper - args.expect) > 1e-3:
            print(f"expected {args.expect}: mismatch")
            failed = True
    if args.bulk_rule:  # every viscosity where the rule adds a bulk viscosity, not only the search's start
        for mu in (0.001, 0.003, 0.01, 0.02, 0.03, 0.0393, 0.05, 0.06, 0.07, 0.08, t / 3 - 1e-6):
            if not stable(mu):
                print(f"grows at mu = {mu} with the bulk viscosity {bulk(mu):.6f}")
                failed = True
    if t != 0.0:
        if stable(0.001):
            print("stable at 0.001: no lower bound above it")
            lower = 0.001
        else:
            lower = bisect(stable, 0.001, 0.5)
            print(f"smallest stable viscosity: {lower:.6f}")
        if args.expect_lower is not None and abs(lower - args.expect_lower) > 1e-4:
            print(f"expected {args.expect_lower}: mismatch")
            failed = True
    if failed:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
