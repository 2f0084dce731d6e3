// The fast kernel's tiles of rows (fluid::Tiles): every row in one tile, in order, no tile above
// its largest size, sizes within one row of each other, a count that the threads divide.
#include <gtest/gtest.h>

#include <algorithm>

#include "fluid/tiles.hpp"

namespace {

void expect_tiles(int ny, int most, int multiple, int count) {
  const fluid::Tiles t(ny, most, multiple);
  EXPECT_EQ(t.count, count) << ny << " rows, at most " << most << ", a multiple of " << multiple;
  EXPECT_EQ(t.begin(0), 0);
  EXPECT_EQ(t.end(t.count - 1), ny);
  int smallest = ny, largest = 0;
  for (int k = 0; k < t.count; ++k) {
    EXPECT_EQ(t.end(k), k + 1 < t.count ? t.begin(k + 1) : ny);
    const int size = t.end(k) - t.begin(k);
    smallest = std::min(smallest, size);
    largest = std::max(largest, size);
  }
  EXPECT_GE(smallest, 1);
  EXPECT_LE(largest, most);
  EXPECT_LE(largest - smallest, 1);
  EXPECT_EQ(largest, t.largest);
}

// A pass's blocks among the threads: every block to one thread, in order, the shares within one
// block of each other.
TEST(Tiles, ThreadSharesCoverTheBlocksInOrder) {
  for (int count : {1, 2, 4, 6, 7, 12})
    for (int threads : {1, 2, 3, 4, 8}) {
      int next = 0, smallest = count, largest = 0;
      for (int k = 0; k < threads; ++k) {
        const fluid::ThreadShare s = fluid::thread_share(count, threads, k);
        EXPECT_EQ(s.begin, next) << count << " blocks, thread " << k << " of " << threads;
        next = s.end;
        smallest = std::min(smallest, s.end - s.begin);
        largest = std::max(largest, s.end - s.begin);
      }
      EXPECT_EQ(next, count);
      EXPECT_LE(largest - smallest, 1);
    }
  EXPECT_EQ(fluid::thread_share(6, 2, 1).begin, 3);
  EXPECT_EQ(fluid::thread_share(7, 2, 0).end, 3);
}

TEST(Tiles, ShareThePlanesRowsEquallyAmongTheThreads) {
  expect_tiles(56, 16, 2, 4);   // the paper's box, the derivatives' tiles: 14 rows each
  expect_tiles(56, 16, 3, 6);   // 9 or 10 rows
  expect_tiles(64, 12, 2, 6);   // 10 or 11 rows (12, 12, 12, 12, 12, 4 before)
  expect_tiles(64, 7, 2, 10);   // collide at 128 x 64 x 64: 6 or 7 rows
  expect_tiles(64, 7, 1, 10);
  expect_tiles(56, 7, 2, 8);    // collide at the paper's size: 7 rows each, as before
  expect_tiles(12, 26, 1, 1);   // one tile holds the plane
  expect_tiles(12, 26, 2, 2);
  expect_tiles(3, 2, 8, 3);     // never more tiles than rows
  expect_tiles(1, 5, 2, 1);
}

// A pass's blocks chunk by chunk (Blocks): with as many chunks as threads (at most the planes),
// thread k's share of the blocks is chunk k's tiles, every one of them.
TEST(Tiles, EachThreadTakesOneChunkOfPlanesWithAllItsTiles) {
  for (int threads : {1, 2, 3, 4, 8})
    for (int tiles : {1, 2, 4, 6}) {
      const fluid::Blocks b(fluid::Tiles(56, (56 + tiles - 1) / tiles, 1), 56, threads);
      ASSERT_EQ(b.tiles.count, tiles);
      EXPECT_EQ(b.chunks.count, threads);
      for (int k = 0; k < threads; ++k) {
        const fluid::ThreadShare s = fluid::thread_share(b.count(), threads, k);
        EXPECT_EQ(s.end - s.begin, tiles) << tiles << " tiles, thread " << k << " of " << threads;
        for (int blk = s.begin; blk < s.end; ++blk) {
          EXPECT_EQ(b.chunk(blk), k);
          EXPECT_EQ(b.tile(blk), blk - s.begin);
        }
        EXPECT_EQ(b.chunks.begin(k), k * 56 / threads);
      }
    }
  EXPECT_EQ(fluid::Blocks(fluid::Tiles(56, 14, 1), 3, 8).chunks.count, 3);  // at most the planes
}

// Collide's chunks: one a thread where each holds 8 planes or more; else the fewest that make
// tiles x chunks a multiple of the threads (at most the planes).
TEST(Tiles, CollideTakesAChunkAThreadWhereTheChunksHoldEightPlanes) {
  EXPECT_EQ(fluid::collide_chunks(56, 4, 1).count, 1);
  EXPECT_EQ(fluid::collide_chunks(56, 4, 2).count, 2);
  EXPECT_EQ(fluid::collide_chunks(56, 4, 3).count, 3);
  EXPECT_EQ(fluid::collide_chunks(56, 4, 7).count, 7);   // 8 planes each
  EXPECT_EQ(fluid::collide_chunks(56, 4, 8).count, 2);   // 7 would be too thin: 32 blocks
  EXPECT_EQ(fluid::collide_chunks(56, 4, 16).count, 4);  // 16 blocks, 14 planes each
  EXPECT_EQ(fluid::collide_chunks(56, 4, 6).count, 6);   // 9 or 10 planes each
  EXPECT_EQ(fluid::collide_chunks(40, 4, 6).count, 3);   // 6 or 7 would be too thin: 12 blocks
  EXPECT_EQ(fluid::collide_chunks(20, 1, 2).count, 2);
  EXPECT_EQ(fluid::collide_chunks(6, 4, 2).count, 1);  // 4 blocks, 2 a thread
  EXPECT_EQ(fluid::collide_chunks(3, 1, 8).count, 3);  // never more chunks than planes
}

// The finite-difference passes' blocks: phi's stencil (8 bytes a node) over whole planes, one
// tile of all the rows; u's (24) and mu and S's (56) in tiles of rows, at the paper's size and
// the bench's; a chunk of planes a thread.
TEST(Tiles, PhisPassTakesWholePlanesAndTheOthersTilesOfRows) {
  for (int threads : {1, 2, 3}) {
    const fluid::FdBlocks phi(105, 56, 56, 8, threads);
    EXPECT_EQ(phi.tiles.count, 1);
    EXPECT_EQ(phi.tiles.largest, 56);
    EXPECT_EQ(phi.chunks.count, threads);
    EXPECT_EQ(phi.chunks.end(threads - 1), 56);
    EXPECT_EQ(phi.count(), threads);
    EXPECT_EQ(fluid::FdBlocks(128, 64, 64, 8, threads).chunks.count, threads);
  }
  const fluid::FdBlocks u(105, 56, 56, 24, 2), viscous(105, 56, 56, 56, 2);
  EXPECT_EQ(u.tiles.count, 4);  // 14 rows each
  EXPECT_EQ(u.chunks.count, 2);
  EXPECT_EQ(viscous.tiles.count, 4);
  const fluid::FdBlocks bench(128, 64, 64, 24, 2);
  EXPECT_EQ(bench.tiles.count, 6);  // 10 or 11 rows
  EXPECT_EQ(bench.chunks.count, 2);
  EXPECT_EQ(bench.count(), 12);
  // 3 planes of 8 bytes a node in a quarter of a MiB: up to 10 922 nodes a plane.
  EXPECT_TRUE(fluid::FdBlocks::whole_planes(128, 85, 8));
  EXPECT_FALSE(fluid::FdBlocks::whole_planes(128, 86, 8));
}

}  // namespace
