#pragma once
// Tolerances of the tests for the fluid's precision (lattice/real.hpp). A double build keeps its
// tolerance; a build with -DRBCFLOW_SINGLE=ON stores the fluid's fields as float, whose unit
// round-off (6e-8) is 5e8 times double's (1.1e-16), and takes the second value, set from what that
// build measures (each test says how).
#include <type_traits>

#include "lattice/real.hpp"

namespace rbcflow_test {

inline constexpr bool kSingle = std::is_same_v<lattice::real, float>;

// `in_double` where the fluid's fields are double, `in_single` where they are float.
constexpr double tolerance(double in_double, double in_single) {
  return kSingle ? in_single : in_double;
}

}  // namespace rbcflow_test
