// The memory of the fields (fluid::StaggeredAllocator): cache-line aligned, each at another
// offset within a page, and a large one at the start of a 2 MiB boundary, in transparent huge
// pages where the kernel gives them.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "fluid/grid.hpp"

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
