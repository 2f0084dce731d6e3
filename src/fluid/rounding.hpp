#pragma once
// phi's store in a single-precision build: stochastic rounding to float.
//
// Rounded to the nearest float at every step, phi lost its changes of less than half a float's
// spacing wherever it changes slowly (the bulk of the plasma, 0.011, spaced 9e-10 in float):
// each step rounded them back to the value before, so that they never added up. The changes
// elsewhere were kept, and Sum phi, conserved exactly by the scheme (model.md §2), wandered: by
// 7.0e-5 of itself in the first 80 000 steps of the paper's constricted pipe, past the run's
// check (1e-4) soon after (docs/performance.md, part 5 (26)). Rounded up or down with the
// probabilities that make the stored value right on average (Croci & Giles 2020; Paxton et al.
// 2022), the changes add up as in double and the rounding errors are unbiased: their sum over the
// box is a random walk of about one spacing per sqrt(nodes) a step.
//
// The random bits are a hash of the node (its global index, the same for any split of the box
// over ranks and any thread count) and of the step: a run gives the same bits on 1 or 2 threads
// and continues exactly from a checkpoint. In a double build phi is stored as it is.
#include <cstdint>
#include <type_traits>

#include "lattice/real.hpp"
#include "lattice/slab.hpp"

namespace fluid {

inline constexpr bool kStochasticPhi = std::is_same_v<lattice::real, float>;

// SplitMix64's finaliser (Steele, Lea & Flood 2014): every bit of z into every bit of the
// result. U: std::uint64_t or a GCC vector of them.
template <class U>
inline U mix64(U z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// The bits of a double below a float's 23 of mantissa.
inline constexpr std::uint64_t kBelowFloat = (std::uint64_t(1) << 29) - 1;

// The seed of a step's rounding (step 0 too gives bits that look random).
inline std::uint64_t rounding_seed(std::uint64_t step) {
  return mix64(step + 0x9e3779b97f4a7c15ULL);
}

// The key of node (x, y, z) of a box of nx planes (a slab's, ghosts included, or the whole box's)
// and ny rows: its global index (z ny + y) NX + global x, NX the whole box's nx, so that a node
// draws the same bits on any split of the box over ranks.
inline std::uint64_t node_key(const lattice::Slab& s, int nx, int ny, int x, int y, int z) {
  const std::uint64_t whole_nx = std::uint64_t(s.split() ? s.period : nx);
  return (std::uint64_t(z) * std::uint64_t(ny) + std::uint64_t(y)) * whole_nx +
         std::uint64_t(s.global(x));
}
// The same for the owned nodes of a row as row_key + x: node_key of the row's first owned node
// less its local x (modulo 2^64), what the fast kernel's vectors add their lanes' x to.
inline std::uint64_t row_key(const lattice::Slab& s, int nx, int ny, int y, int z) {
  return node_key(s, nx, ny, s.halo, y, z) - std::uint64_t(s.halo);
}

// v, a double (or a GCC vector of L doubles, U the vector of L uint64), rounded to the float
// below or above it in magnitude, up with probability (v - below) / (above - below), by the
// random bits of the node `key` (or L consecutive nodes key, key + 1, ...) at `seed`: the
// double's low 29 bits plus 29 random ones, carried into the float's last bit or not. The
// result is a double that converts to float exactly. (phi is finite and within float's range.)
template <class D, class U>
inline D round_stochastic(D v, U key, std::uint64_t seed) {
  const U bits = mix64(key ^ seed) & kBelowFloat;
  U u;
  static_assert(sizeof u == sizeof v);
  __builtin_memcpy(&u, &v, sizeof u);
  u = (u + bits) & ~kBelowFloat;
  __builtin_memcpy(&v, &u, sizeof v);
  return v;
}

}  // namespace fluid
