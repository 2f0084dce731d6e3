// The memory of the fields (fluid::StaggeredAllocator): cache-line aligned, each at another
// offset within a page, and a large one at the start of a 2 MiB boundary, in transparent huge
// pages where the kernel gives them.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

#include "fluid/grid.hpp"

#if defined(__linux__)
#include <sys/resource.h>
#endif

namespace {

std::uintptr_t address(const fluid::Field& f) {
  return reinterpret_cast<std::uintptr_t>(f.data());
}

// The kernel's mode of transparent huge pages ("always", "madvise" or "never"), "" if unknown.
std::string huge_page_mode() {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  std::getline(in, line);
  const auto open = line.find('['), close = line.find(']');
  return open == std::string::npos || close == std::string::npos
             ? ""
             : line.substr(open + 1, close - open - 1);
}

// The kB of huge pages backing the mapping that holds address a (/proc/self/smaps), -1 if none.
long huge_kb_at(std::uintptr_t a) {
  std::ifstream in("/proc/self/smaps");
  std::string line;
  bool inside = false;
  while (std::getline(in, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = lo <= a && a < hi;
      continue;
    }
    if (inside && line.rfind("AnonHugePages:", 0) == 0) return std::stol(line.substr(14));
  }
  return -1;
}

TEST(Fields, CacheLineAlignedAtStaggeredPageOffsets) {
  std::set<std::uintptr_t> offsets;
  std::vector<fluid::Field> fields;
  for (int k = 0; k < 8; ++k) {
    fields.emplace_back(1000, 1.0);
    EXPECT_EQ(address(fields.back()) % 64, 0u);
    offsets.insert(address(fields.back()) % 4096);
  }
  EXPECT_EQ(offsets.size(), 8u) << "8 fields, 8 different offsets within a page";
  for (const fluid::Field& f : fields)
    EXPECT_EQ(f[999], 1.0);
}

TEST(Fields, LargeOnesBeginAtAHugePageBoundary) {
  constexpr std::size_t n = (std::size_t(4) << 20) / sizeof(fluid::real);  // 4 MiB
  EXPECT_TRUE(fluid::field_in_huge_pages(n * sizeof(fluid::real)));
  EXPECT_FALSE(fluid::field_in_huge_pages(std::size_t(1) << 20));
  std::set<std::uintptr_t> offsets;
  for (int k = 0; k < 3; ++k) {
    const fluid::Field f(n, 2.0);
    const std::uintptr_t a = address(f), within = a % (std::uintptr_t(2) << 20);
    EXPECT_EQ(a % 64, 0u);
    EXPECT_GE(within, 64u);  // the pointer to free is stored before the field
    EXPECT_LT(within, 64u + 4096u) << "within the first page after a 2 MiB boundary";
    offsets.insert(within);
    EXPECT_EQ(f[n - 1], 2.0);
  }
  EXPECT_EQ(offsets.size(), 3u);
}

// The field written (its pages touched after the advice) lies in huge pages: at least the one
// 2 MiB page wholly inside a 4 MiB field. Where the kernel gives none (mode "never"), skipped.
TEST(Fields, LargeOnesInTransparentHugePages) {
  const std::string mode = huge_page_mode();
  if (mode != "always" && mode != "madvise") GTEST_SKIP() << "transparent huge pages: " << mode;
  constexpr std::size_t n = (std::size_t(4) << 20) / sizeof(fluid::real);
  const fluid::Field f(n, 3.0);
  EXPECT_GE(huge_kb_at(address(f)), 2048) << "mode " << mode;
}

}  // namespace

namespace {

std::uintptr_t address(const fluid::real* p) {
  return reinterpret_cast<std::uintptr_t>(p);
}

TEST(FieldBlock, FieldsAtTheCompileTimeStrideZeroedAndDeepCopied) {
  const std::size_t n = 5000;
  fluid::FieldBlock b(3, n);
  if (b.stride() != fluid::kBlockStride) GTEST_SKIP() << "the reservation refused: packed";
  EXPECT_EQ(b.count(), 3);
  EXPECT_EQ(b.size(), n);
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(b.field(j) - b.field(0), std::ptrdiff_t(j) * fluid::kBlockStride);
    EXPECT_EQ(address(b.field(j)) % 64, 0u);
    for (std::size_t i = 0; i < n; ++i)
      ASSERT_EQ(b.field(j)[i], 0.0);
    b.field(j)[n - 1] = fluid::real(j + 1);
  }
  fluid::FieldBlock c(b);
  EXPECT_NE(c.field(0), b.field(0));
  EXPECT_EQ(c.field(2)[n - 1], 3.0);
  c.field(2)[n - 1] = 7.0;
  EXPECT_EQ(b.field(2)[n - 1], 3.0) << "a copy is deep";
  fluid::FieldBlock d(std::move(c));
  EXPECT_EQ(c.count(), 0);
  EXPECT_EQ(d.field(2)[n - 1], 7.0);
  b = std::move(d);
  EXPECT_EQ(b.field(2)[n - 1], 7.0);
  const fluid::FieldBlock& same = b;
  b = same;  // copy-assigned to itself: unchanged
  EXPECT_EQ(b.field(2)[n - 1], 7.0);
  fluid::FieldBlock e;
  e = b;
  EXPECT_NE(e.field(2), b.field(2));
  EXPECT_EQ(e.field(2)[n - 1], 7.0);
  b = fluid::FieldBlock(2, 10);
  EXPECT_EQ(b.size(), 10u);
  EXPECT_EQ(e.field(2)[n - 1], 7.0);
  EXPECT_THROW(fluid::FieldBlock(2, 100, 64), std::invalid_argument);
}

// A field larger than the compile-time stride allows gets a stride of its own (only mapped, not
// touched, here: 2 x 256 MiB of address space).
TEST(FieldBlock, LargeFieldsGetAStrideOfTheirOwn) {
  const std::size_t n = std::size_t(fluid::kBlockStride);
  const fluid::FieldBlock b(2, n);
  EXPECT_GT(b.stride(), std::ptrdiff_t(n));
  EXPECT_NE(b.stride(), fluid::kBlockStride);
  EXPECT_EQ(b.field(1) - b.field(0), b.stride());
  EXPECT_EQ(address(b.field(1)) % 64, 0u);
  const fluid::FieldBlock given(2, 100, 128);
  EXPECT_EQ(given.stride(), 128);
}

// The fluid's 24 fields, 7 of them in Derived's block, each at its own offset within a page, so
// that no two share a set of the L1 cache; the block's fields where its FieldRefs point, after
// a copy and a move too; a large block in huge pages.
TEST(FieldBlock, DerivedsFieldsAtTheirOwnPageOffsets) {
  const std::size_t n = (std::size_t(4) << 20) / sizeof(fluid::real);
  const fluid::Fields f(n);
  fluid::Derived d(n);
  if (d.viscous_in.stride() != fluid::kBlockStride) GTEST_SKIP() << "the reservation refused";
  const fluid::FieldRef* refs[] = {&d.mu, &d.sxx, &d.syy, &d.szz, &d.sxy, &d.sxz, &d.syz};
  for (int j = 0; j < fluid::Derived::kViscousIn; ++j) {
    EXPECT_EQ(refs[j]->data(), d.viscous_in.field(j));
    EXPECT_EQ(refs[j]->size(), n);
  }
  std::set<std::uintptr_t> offsets;
  const fluid::Field* separate[] = {&f.phi, &f.p,  &f.ux, &f.uy, &f.uz, &d.chem,
                                    &d.gx,  &d.gy, &d.gz, &d.vx, &d.vy, &d.vz};
  for (const fluid::Field* g : separate)
    offsets.insert(address(g->data()) % 4096);
  for (const fluid::FieldRef* r : refs)
    offsets.insert(address(r->data()) % 4096);
  EXPECT_EQ(offsets.size(), 19u);
  d.syz[n - 1] = 4.0;
  fluid::Derived copy(d);
  EXPECT_EQ(copy.syz.data(), copy.viscous_in.field(fluid::Derived::kSyz));
  EXPECT_EQ(copy.syz[n - 1], 4.0);
  EXPECT_TRUE(copy.syz == d.syz);
  copy.syz[n - 1] = 5.0;
  EXPECT_EQ(d.syz[n - 1], 4.0);
  EXPECT_FALSE(copy.syz == d.syz);
  const fluid::Derived moved(std::move(copy));
  EXPECT_EQ(moved.syz.data(), moved.viscous_in.field(fluid::Derived::kSyz));
  EXPECT_EQ(moved.syz[n - 1], 5.0);
  EXPECT_EQ(copy.syz.size(), 0u);
  // Assigned, by copy and by move: the FieldRefs follow the block.
  fluid::Derived assigned(10);
  assigned = moved;
  EXPECT_EQ(assigned.mu.data(), assigned.viscous_in.field(fluid::Derived::kMu));
  EXPECT_EQ(assigned.syz.data(), assigned.viscous_in.field(fluid::Derived::kSyz));
  EXPECT_EQ(assigned.syz.size(), n);
  EXPECT_EQ(assigned.syz[n - 1], 5.0);
  assigned = fluid::Derived(20);
  EXPECT_EQ(assigned.sxx.data(), assigned.viscous_in.field(fluid::Derived::kSxx));
  EXPECT_EQ(assigned.sxx.size(), 20u);
  const std::string mode = huge_page_mode();
  if (mode == "always" || mode == "madvise") {
    fluid::real* last = d.viscous_in.field(fluid::Derived::kSyz);
    for (std::size_t i = 0; i < n; ++i)
      last[i] = 1.0;
    EXPECT_GE(huge_kb_at(address(last)), 2048) << "mode " << mode;
  }
}

}  // namespace

namespace {

// Where the address space is limited (ulimit -v) below the block's reservation, the fields are
// packed at a stride of their own; the run goes on. In a child process, whose limit the test
// sets (not under AddressSanitizer, whose shadow memory needs far more address space).
TEST(FieldBlockDeathTest, PackedWhereTheAddressSpaceIsLimited) {
#if defined(__SANITIZE_ADDRESS__) || !defined(__linux__)
  GTEST_SKIP() << "needs RLIMIT_AS, and no AddressSanitizer";
#else
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        rlimit limit{};
        getrlimit(RLIMIT_AS, &limit);
        limit.rlim_cur = rlim_t(1) << 30;  // 1 GiB: less than 7 fields at kBlockStride
        if (setrlimit(RLIMIT_AS, &limit) != 0) std::exit(2);
        fluid::Derived d(1000);
        const bool packed =
            d.viscous_in.stride() < fluid::kBlockStride &&
            d.viscous_in.field(6) - d.viscous_in.field(0) == 6 * d.viscous_in.stride() &&
            d.syz.data() == d.viscous_in.field(fluid::Derived::kSyz);
        d.syz[999] = 1.0;
        std::exit(packed && d.syz[999] == 1.0 ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
#endif
}

}  // namespace
