#pragma once
// Short vectors for the kernels' explicit SIMD (GCC's vector extensions): Lanes<L>::D holds L
// doubles (Lanes<L>::K L uint64), Lanes<L>::R L values of the fluid's precision, Lanes<L>::F L of
// the finite-difference passes' arithmetic (fd_real); element_t is a lane's type; in_vectors_8_4_1
// walks a range in vectors of 8, then 4, then single lanes.
#include <cstdint>
#include <type_traits>
#include <utility>

#include "lattice/real.hpp"

namespace lattice {

template <int L>
struct Lanes;
template <>
struct Lanes<1> {
  using D = double __attribute__((vector_size(sizeof(double))));
  using K = std::uint64_t __attribute__((vector_size(sizeof(std::uint64_t))));
  using R = real __attribute__((vector_size(sizeof(real))));
  using F = fd_real __attribute__((vector_size(sizeof(fd_real))));
};
template <>
struct Lanes<4> {
  using D = double __attribute__((vector_size(4 * sizeof(double))));
  using K = std::uint64_t __attribute__((vector_size(4 * sizeof(std::uint64_t))));
  using R = real __attribute__((vector_size(4 * sizeof(real))));
  using F = fd_real __attribute__((vector_size(4 * sizeof(fd_real))));
};
template <>
struct Lanes<8> {
  using D = double __attribute__((vector_size(8 * sizeof(double))));
  using K = std::uint64_t __attribute__((vector_size(8 * sizeof(std::uint64_t))));
  using R = real __attribute__((vector_size(8 * sizeof(real))));
  using F = fd_real __attribute__((vector_size(8 * sizeof(fd_real))));
};

// The type of a lane of T: T itself for a scalar (double, float), the element's for a short
// vector, so that a template on either can write its constants in the type it computes in.
template <class T, class = void>
struct element {
  using type = T;
};
template <class T>
struct element<T, std::void_t<decltype(std::declval<T>()[0])>> {
  using type = std::remove_cvref_t<decltype(std::declval<T>()[0])>;
};
template <class T>
using element_t = typename element<T>::type;

// f(std::integral_constant<int, L>{}, x) for the x that cover [0, n): vectors of 8 while 8 fit,
// then one of 4 if 4 fit, then single lanes; x ascending.
template <class F>
inline void in_vectors_8_4_1(std::uint32_t n, F&& f) {
  std::uint32_t x = 0;
  for (; x + 8 <= n; x += 8)
    f(std::integral_constant<int, 8>{}, x);
  for (; x + 4 <= n; x += 4)
    f(std::integral_constant<int, 4>{}, x);
  for (; x < n; ++x)
    f(std::integral_constant<int, 1>{}, x);
}

// The vectors (of any width) that in_vectors_8_4_1 takes [0, n) in.
inline std::uint32_t vectors_8_4_1(std::uint32_t n) {
  std::uint32_t count = 0;
  in_vectors_8_4_1(n, [&](auto, std::uint32_t) { ++count; });
  return count;
}

}  // namespace lattice
