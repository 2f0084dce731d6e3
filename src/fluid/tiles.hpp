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

// The blocks [begin, end) of a pass's `count` that thread k of `threads` takes: consecutive, their
// numbers differing by one at most, the same in every call. Where every pass has one chunk of
// planes and a multiple of the threads as tiles (the paper's size and the bench's on 2 threads),
// thread k takes the rows from floor(k ny / threads) to floor((k + 1) ny / threads) in every pass
// and every step, so that the fields it wrote in one pass are still in its own core's caches when
// the next reads them. (OpenMP's dynamic schedule, which gave each tile to whichever thread came
// first, moved them between the cores: the fluid step at 128 x 64 x 64 on 2 threads took 7.9 ms
// that way against 6.5 ms so, 1.6 times as fast as on 1 thread against 2.0 times:
// docs/performance.md, part 5 (30).) With 3 threads or more the shares are fixed whatever the
// rows cost: in a pipe the middle rows hold more live nodes (not measured here).
struct ThreadShare {
  int begin = 0, end = 0;
};
inline ThreadShare thread_share(int count, int threads, int k) {
  return {int(std::int64_t(k) * count / threads), int(std::int64_t(k + 1) * count / threads)};
}

// The nz planes in chunks of consecutive planes, for a pass whose `tiles` tiles of rows must not
// change with the number of threads (collide's): as many chunks (at most nz) as make
// tiles x chunks a multiple of the threads, so that each thread takes the same number of
// blocks. One chunk where the threads divide the tiles.
inline Tiles plane_chunks(int nz, int tiles, int threads) {
  return Tiles(nz, nz, threads / std::gcd(tiles, threads));
}

// The blocks of a finite-difference pass (kernel_fast.cpp, for_rows): tiles of rows x chunks of
// planes, each block taken by one thread (thread_share). Where 3 whole planes of the fields whose
// neighbours the pass reads (stencil_bytes a node) take at most plane_window bytes, a quarter of a
// 1 MiB L2, one tile a thread, of its share of the rows: each thread's fields stream in runs of
// that many whole rows. (Before, one tile of all the rows and a chunk of planes a thread: phi's
// pass then split the box by z where the others split it by y, and every field it read or
// wrote moved between the cores; docs/performance.md, part 5 (30).) Otherwise tiles whose 3
// planes of the 22 fields a pass touches at most take about 1 MB, as many as a multiple of the
// threads. One chunk of all the planes in both.
struct FdBlocks {
  static constexpr double plane_window = 256.0 * 1024, tile_window = 1.0e6, tile_bytes = 22 * 8;
  Tiles tiles, chunks;
  FdBlocks(int nx, int ny, int nz, double stencil_bytes, int threads)
      : tiles(whole_planes(nx, ny, stencil_bytes)
                  ? Tiles(ny, ny, threads)
                  : Tiles(ny, std::max(int(tile_window / (3 * tile_bytes * nx)) - 2, 2), threads)),
        chunks(nz, nz, 1) {}
  static bool whole_planes(int nx, int ny, double stencil_bytes) {
    return 3.0 * nx * ny * stencil_bytes <= plane_window;
  }
  int count() const { return tiles.count * chunks.count; }
};

}  // namespace fluid
