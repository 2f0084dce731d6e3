#pragma once
// D3Q15 velocity set in the paper's order (Eq. 4) and the weights of Eq. 12.
// Index 0 here is the paper's i = 1 (the rest particle); index q is the paper's q + 1.
#include <array>

namespace lattice {

inline constexpr int Q = 15;

inline constexpr std::array<int, Q> cx = {0, 1, 0, -1, 0, 0, 0, 1, -1, -1, 1, 1, -1, -1, 1};
inline constexpr std::array<int, Q> cy = {0, 0, 1, 0, -1, 0, 0, 1, 1, -1, -1, 1, 1, -1, -1};
inline constexpr std::array<int, Q> cz = {0, 0, 0, 0, 0, 1, -1, 1, 1, 1, 1, -1, -1, -1, -1};

// E_i (Eq. 12): 2/9 rest, 1/9 faces, 1/72 corners.
inline constexpr std::array<double, Q> E = {
    2.0 / 9.0,  1.0 / 9.0,  1.0 / 9.0,  1.0 / 9.0,  1.0 / 9.0,  1.0 / 9.0,  1.0 / 9.0, 1.0 / 72.0,
    1.0 / 72.0, 1.0 / 72.0, 1.0 / 72.0, 1.0 / 72.0, 1.0 / 72.0, 1.0 / 72.0, 1.0 / 72.0};

// H_i (Eq. 12): 1 for the rest particle, 0 otherwise.
inline constexpr std::array<double, Q> H = {1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};

// F_i (Eq. 12): -7/3 for the rest particle, 3 E_i otherwise.
inline constexpr std::array<double, Q> F = {
    -7.0 / 3.0, 3.0 / 9.0,  3.0 / 9.0,  3.0 / 9.0,  3.0 / 9.0,  3.0 / 9.0,  3.0 / 9.0, 3.0 / 72.0,
    3.0 / 72.0, 3.0 / 72.0, 3.0 / 72.0, 3.0 / 72.0, 3.0 / 72.0, 3.0 / 72.0, 3.0 / 72.0};

constexpr int opposite_of(int i) {
  for (int j = 0; j < Q; ++j) {
    if (cx[j] == -cx[i] && cy[j] == -cy[i] && cz[j] == -cz[i]) return j;
  }
  return -1;
}

inline constexpr std::array<int, Q> opposite = [] {
  std::array<int, Q> o{};
  for (int i = 0; i < Q; ++i)
    o[i] = opposite_of(i);
  return o;
}();

}  // namespace lattice
