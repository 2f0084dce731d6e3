#pragma once
// The ny rows of a plane in tiles of consecutive rows along y, each tile taken by one thread (the
// fast kernel's passes, kernel_fast.cpp; collide's tiles in chunks of planes, plane_chunks, each
// chunk by one thread): of at most `most` rows, as many tiles as a multiple of
// `multiple` (but no more than the rows), their sizes differing by one row at most, so that the
// threads' shares are equal where the rows cost the same and the threads divide `multiple`.
// (Tiles of at most 16 rows cut the paper's ny = 56 into 16, 16, 16 and 8: one of 2 threads took
// 32 rows, the other 24.)
#include <algorithm>
#include <cstdint>
#include <numeric>

namespace fluid {

struct Tiles {
  int ny = 0, count = 0, largest = 0;
  Tiles(int ny_, int most, int multiple) : ny(ny_) {
    const int fewest = (ny + most - 1) / most;
    count = std::min(ny, (fewest + multiple - 1) / multiple * multiple);
    largest = (ny + count - 1) / count;
  }
  int begin(int t) const { return int(std::int64_t(t) * ny / count); }
  int end(int t) const { return begin(t + 1); }
};

// The nz planes in chunks of consecutive planes, for a pass whose `tiles` tiles of rows must not
// change with the number of threads (collide's): as many chunks (at most nz) as make
// tiles x chunks a multiple of the threads, so that each thread takes the same number of
// blocks. One chunk where the threads divide the tiles.
inline Tiles plane_chunks(int nz, int tiles, int threads) {
  return Tiles(nz, nz, threads / std::gcd(tiles, threads));
}

}  // namespace fluid
