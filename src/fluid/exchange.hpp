#pragma once
// What a box split into slabs along x needs from the other slabs (lattice::Slab, fluid::Box):
// the ghost planes of the fields the passes read, sums over the ranks for the immersed boundary
// (a wall point's or a vertex's stencil that spans two slabs), and rank 0's view of the whole box
// for the outputs. parallel::MpiExchange implements it with MPI; without one (nullptr) the box is
// whole and nothing is exchanged.
#include <span>
#include <string>

#include "fluid/grid.hpp"

namespace fluid {

class Exchange {
 public:
  virtual ~Exchange() = default;
  virtual int rank() const = 0;
  virtual int ranks() const = 0;
  // Fills the two ghost planes of each field with the neighbouring slabs' planes as they are
  // (the pressure jump across the periodic boundary is the fluid's business: fluid::step); each
  // field given by its first element, box.size() elements.
  virtual void halo(const Box& box, std::span<real* const> fields) = 0;
  // Element-wise sum over the ranks; every rank gets the same bits.
  virtual void sum(std::span<double> v) = 0;
  virtual double max(double v) = 0;
  // The owned planes of every slab into `whole` on rank 0 (fields of the whole box there; not
  // touched on other ranks), field by field.
  virtual void gather(const Box& box, std::span<const Field* const> local,
                      std::span<Field* const> whole) = 0;
  // Rank 0's string on every rank.
  virtual std::string broadcast(const std::string& s) = 0;
};

}  // namespace fluid
