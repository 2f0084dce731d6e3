#pragma once
// A box split into slabs along x (the axis of the pipe and of the periodic pressure drop): the
// slab a process owns, its ghost planes, and where the other slabs begin. Plain integers, shared
// by the lattice (fluid::Box) and the immersed-boundary stencils (ibm::Grid).
#include <vector>

namespace lattice {

struct Slab {
  int period = 0;          // the whole box's nx (0: not split; local x is global x)
  int first = 0;           // global x of the first owned plane
  int count = 0;           // owned planes
  int halo = 0;            // ghost planes on each side (local x = halo is global x = first)
  std::vector<int> begin;  // global x where each slab begins, in rank order, then period

  bool split() const { return period > 0; }
  // Local x of the global x (any integer, taken modulo the period), or -1 when not owned.
  int local(int gx) const {
    if (!split()) return gx;
    const int l = ((gx - first) % period + period) % period;
    return l < count ? l + halo : -1;
  }
  // Global x in [0, period) of a local x (ghosts included).
  int global(int lx) const {
    if (!split()) return lx;
    return ((lx - halo + first) % period + period) % period;
  }
  // The slab that owns global x.
  int owner(int gx) const {
    if (!split()) return 0;
    const int g = ((gx % period) + period) % period;
    int s = 0;
    while (s + 1 < int(begin.size()) - 1 && begin[std::size_t(s) + 1] <= g)
      ++s;
    return s;
  }
};

// `ranks` slabs of nx planes as even as they can be (the first nx % ranks one plane wider),
// rank `rank`'s with one ghost plane on each side.
inline Slab split_x(int nx, int ranks, int rank) {
  Slab s;
  s.period = nx;
  s.halo = 1;
  for (int r = 0; r <= ranks; ++r)
    s.begin.push_back(r * (nx / ranks) + (r < nx % ranks ? r : nx % ranks));
  s.first = s.begin[std::size_t(rank)];
  s.count = s.begin[std::size_t(rank) + 1] - s.first;
  return s;
}

}  // namespace lattice
