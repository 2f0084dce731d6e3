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

// The blocks of a finite-difference pass (kernel_fast.cpp, for_rows): tiles of rows x chunks of
// planes, each block taken by one thread. Where 3 whole planes of the fields whose neighbours the
// pass reads (stencil_bytes a node) take at most plane_window bytes, a quarter of a 1 MiB L2, one
// tile of all the rows and `threads` chunks of planes: each thread's fields stream as one run of
// whole planes. Otherwise tiles whose 3 planes of the 22 fields a pass touches at most take
// about 1 MB, as many as a multiple of the threads, and one chunk of all the planes.
struct FdBlocks {
  static constexpr double plane_window = 256.0 * 1024, tile_window = 1.0e6, tile_bytes = 22 * 8;
  Tiles tiles, chunks;
  FdBlocks(int nx, int ny, int nz, double stencil_bytes, int threads)
      : tiles(whole_planes(nx, ny, stencil_bytes)
                  ? Tiles(ny, ny, 1)
                  : Tiles(ny, std::max(int(tile_window / (3 * tile_bytes * nx)) - 2, 2), threads)),
        chunks(whole_planes(nx, ny, stencil_bytes) ? Tiles(nz, nz, threads) : Tiles(nz, nz, 1)) {}
  static bool whole_planes(int nx, int ny, double stencil_bytes) {
    return 3.0 * nx * ny * stencil_bytes <= plane_window;
  }
  int count() const { return tiles.count * chunks.count; }
};

}  // namespace fluid
