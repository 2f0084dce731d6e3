#pragma once
// The ny rows of a plane in tiles of consecutive rows along y (the fast kernel's passes,
// kernel_fast.cpp, sweep each tile along z; the planes go in chunks, one a thread: Blocks): of at
// most `most` rows, as many tiles as a multiple of `multiple` (but no more than the rows), their
// sizes differing by one row at most. (Tiles of at most 16 rows cut the paper's ny = 56 into 16,
// 16, 16 and 8.) The same for the planes in chunks: Tiles(nz, nz, threads), one chunk a thread.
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
// numbers differing by one at most, the same in every call.
struct ThreadShare {
  int begin = 0, end = 0;
};
inline ThreadShare thread_share(int count, int threads, int k) {
  return {int(std::int64_t(k) * count / threads), int(std::int64_t(k + 1) * count / threads)};
}

// A pass's blocks: its tiles of rows x chunks of planes, chunk by chunk (block b: tile b % tiles,
// chunk b / tiles), with as many chunks as threads (at most nz). So thread k takes chunk k, the
// planes floor(k nz / threads) to floor((k + 1) nz / threads), every tile of it, in every pass
// and every step (thread_share): the fields it wrote in one pass are still in its own core's
// caches when the next pass reads them, and the wall's points, held in the order of their nodes
// (z first), split among the threads by the same planes. (OpenMP's dynamic schedule, which gave
// each tile to whichever thread came first, moved them between the cores: the fluid step at 128
// x 64 x 64 on 2 threads took 7.9 ms that way against 6.5 ms, 1.6 times as fast as on 1 thread
// against 2.0 times; the planes shared, not the rows, took the paper's size's fluid step another
// 5-8 % shorter: docs/performance.md, part 5 (30).) The shares are fixed whatever the planes
// cost: in a pipe the middle planes hold more live nodes, equal halves on 2 threads (a pipe is
// symmetric in z), not thirds on 3 (not measured). A chunk's planes beside it are computed as
// every plane is (collide's compute_plane; the finite differences read them): no bit changes.
// (Collide's chunks only where they are thick enough: collide_chunks.)
struct Blocks {
  Tiles tiles, chunks;
  Blocks(Tiles tiles_, int nz, int threads) : tiles(tiles_), chunks(nz, nz, threads) {}
  Blocks(Tiles tiles_, Tiles chunks_) : tiles(tiles_), chunks(chunks_) {}
  int count() const { return tiles.count * chunks.count; }
  int tile(int b) const { return b % tiles.count; }
  int chunk(int b) const { return b / tiles.count; }
};

// Collide's chunks of planes. The first plane of each chunk computes the populations of the
// planes beside it too (its tiles' planes z - 1 and z + 1): 2 more planes a chunk, 2 of 30 for
// 2 threads at the paper's nz = 56, but 2 of 5.5 for 16. So a chunk a thread (Blocks, as the
// finite-difference passes) where each holds at least kMinPlanes planes; otherwise, as before
// the threads shared the planes, the fewest chunks that make tiles x chunks a multiple of the
// threads (each thread the same number of blocks; one chunk where the threads divide the
// tiles), and the passes' planes no longer line up (not measured: this machine has 2 cores).
inline constexpr int kMinPlanes = 8;
inline Tiles collide_chunks(int nz, int tiles, int threads) {
  if (nz >= kMinPlanes * threads) return Tiles(nz, nz, threads);
  return Tiles(nz, nz, threads / std::gcd(tiles, threads));
}

// The blocks of a finite-difference pass (kernel_fast.cpp, for_rows). Where 3 whole planes of the
// fields whose neighbours the pass reads (stencil_bytes a node) take at most plane_window bytes,
// a quarter of a 1 MiB L2, one tile of all the rows: each thread's fields stream as one run of
// whole planes. Otherwise tiles whose 3 planes of the 22 fields a pass touches at most take
// about 1 MB.
struct FdBlocks : Blocks {
  static constexpr double plane_window = 256.0 * 1024, tile_window = 1.0e6, tile_bytes = 22 * 8;
  FdBlocks(int nx, int ny, int nz, double stencil_bytes, int threads)
      : Blocks(whole_planes(nx, ny, stencil_bytes)
                   ? Tiles(ny, ny, 1)
                   : Tiles(ny, std::max(int(tile_window / (3 * tile_bytes * nx)) - 2, 2), 1),
               nz, threads) {}
  static bool whole_planes(int nx, int ny, double stencil_bytes) {
    return 3.0 * nx * ny * stencil_bytes <= plane_window;
  }
};

}  // namespace fluid
