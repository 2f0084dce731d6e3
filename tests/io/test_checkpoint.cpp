// Checkpoints: bit-exact round trips, the documented layout, and every damaged file refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "io/checkpoint.hpp"
#include "io/files.hpp"

namespace {

using namespace std::string_literals;
namespace fs = std::filesystem;

// Each test gets an empty folder of its own, removed afterwards.
class Checkpoint : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() /
           ("rbcflow_test_checkpoint_" + std::to_string(::getpid()) + "_" + test);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path dir_;
};

std::vector<std::uint64_t> bits(const std::vector<double>& v) {
  std::vector<std::uint64_t> b(v.size());
  std::transform(v.begin(), v.end(), b.begin(),
                 [](double x) { return std::bit_cast<std::uint64_t>(x); });
  return b;
}

// The message of the CheckpointError that reading `path` throws (any other exception escapes).
std::string error_of(const fs::path& path) {
  try {
    (void)io::read_checkpoint(path);
  } catch (const io::CheckpointError& e) {
    return e.what();
  }
  return "no CheckpointError";
}

// A few entries of every kind, small enough to damage at every byte.
io::Checkpoint small() {
  io::Checkpoint cp;
  cp.arrays["phi"] = {0.5, -0.0, std::numeric_limits<double>::quiet_NaN()};
  cp.arrays["empty"] = {};
  cp.integers["step"] = 42;
  cp.texts["case"] = "[lattice]\nnx = 4\n";
  return cp;
}

TEST_F(Checkpoint, ChecksumIsFnv1a64) {
  EXPECT_EQ(io::fnv1a64(""), 0xcbf29ce484222325u);
  EXPECT_EQ(io::fnv1a64("a"), 0xaf63dc4c8601ec8cu);
  EXPECT_EQ(io::fnv1a64("foobar"), 0x85944171f73967e8u);
}

TEST_F(Checkpoint, RoundTripIsBitExact) {
  io::Checkpoint cp;
  std::vector<double> special;
  // NaNs with payloads (quiet, signalling, negative), -0, denormals, infinities, the largest.
  const std::uint64_t patterns[] = {0x7ff8000000000123, 0x7ff0000000000001, 0xfff80000deadbeef,
                                    0x8000000000000000, 0x0000000000000001, 0x000fffffffffffff,
                                    0x7ff0000000000000, 0xfff0000000000000, 0x7fefffffffffffff};
  for (const std::uint64_t b : patterns)
    special.push_back(std::bit_cast<double>(b));
  special.push_back(5e-324);
  cp.arrays["special"] = special;
  std::mt19937_64 rng(7);
  std::vector<double> big(1'000'000);
  for (double& x : big)
    x = std::bit_cast<double>(rng());  // every bit pattern, NaNs included
  cp.arrays["big"] = big;
  cp.arrays["empty"] = {};
  cp.arrays["x"] = {1.0};
  cp.integers = {{"x", -1},
                 {"zero", 0},
                 {"negative", -123456789012},
                 {"min", std::numeric_limits<std::int64_t>::min()},
                 {"max", std::numeric_limits<std::int64_t>::max()}};
  cp.texts = {{"case", "[lattice]\nnx = 4\r\n\n"},
              {"nul", "a\0b\0"s},
              {"empty", ""},
              {"", "an empty name"}};
  std::string all_bytes(256, '\0');
  for (int i = 0; i < 256; ++i)
    all_bytes[std::size_t(i)] = char(i);
  cp.texts["bytes"] = all_bytes;

  const fs::path path = dir_ / "run.ckpt";
  io::write_checkpoint(path, cp);
  const io::Checkpoint back = io::read_checkpoint(path);
  EXPECT_EQ(back.source, path);
  ASSERT_EQ(back.arrays.size(), cp.arrays.size());
  for (const auto& [name, v] : cp.arrays)
    EXPECT_EQ(bits(back.array(name)), bits(v)) << name;
  EXPECT_EQ(back.array("special")[9], std::numeric_limits<double>::denorm_min());
  EXPECT_TRUE(std::signbit(back.array("special")[3]));
  EXPECT_EQ(back.integers, cp.integers);
  EXPECT_EQ(back.texts, cp.texts);
  EXPECT_EQ(back.text("nul").size(), 4u);
}

TEST_F(Checkpoint, EmptyCheckpointRoundTrips) {
  const fs::path path = dir_ / "empty.ckpt";
  io::write_checkpoint(path, {});
  EXPECT_EQ(fs::file_size(path), 32u);  // header and checksum
  const io::Checkpoint back = io::read_checkpoint(path);
  EXPECT_TRUE(back.arrays.empty());
  EXPECT_TRUE(back.integers.empty());
  EXPECT_TRUE(back.texts.empty());
}

// The byte layout of the header comment, which readers in other languages rely on.
TEST_F(Checkpoint, LayoutIsAsDocumented) {
  io::Checkpoint cp;
  cp.texts["t"] = "hi";
  cp.integers["n"] = -2;
  cp.arrays["x"] = {1.0};
  const fs::path path = dir_ / "layout.ckpt";
  io::write_checkpoint(path, cp);
  const std::string expected =
      "RBCFLOWCKPT\0"
      "\x01\0\0\0"
      "\x5c\0\0\0\0\0\0\0"  // 92 bytes in all
      "\x01"
      "\x01\0\0\0"
      "x"
      "\x08\0\0\0\0\0\0\0"
      "\0\0\0\0\0\0\xf0\x3f"  // 1.0
      "\x02"
      "\x01\0\0\0"
      "n"
      "\x08\0\0\0\0\0\0\0"
      "\xfe\xff\xff\xff\xff\xff\xff\xff"  // -2
      "\x03"
      "\x01\0\0\0"
      "t"
      "\x02\0\0\0\0\0\0\0"
      "hi"s;
  const std::string file = io::read_file(path);
  ASSERT_EQ(file.size(), expected.size() + 8);
  EXPECT_EQ(file.substr(0, expected.size()), expected);
  std::uint64_t checksum = 0;
  std::memcpy(&checksum, file.data() + expected.size(), sizeof checksum);
  EXPECT_EQ(checksum, io::fnv1a64(expected));
}

TEST_F(Checkpoint, MissingFileIsNamed) {
  const fs::path path = dir_ / "absent.ckpt";
  EXPECT_EQ(error_of(path),
            "checkpoint '" + path.string() + "': cannot be read (No such file or directory)");
  EXPECT_EQ(error_of(dir_).rfind("checkpoint '" + dir_.string() + "': cannot be read", 0), 0u);
}

TEST_F(Checkpoint, EveryTruncationIsRefused) {
  const fs::path good = dir_ / "good.ckpt";
  io::write_checkpoint(good, small());
  const std::string file = io::read_file(good);
  const fs::path cut = dir_ / "cut.ckpt";
  for (std::size_t n = 0; n < file.size(); ++n) {
    io::write_file_atomic(cut, std::string_view(file).substr(0, n));
    EXPECT_EQ(error_of(cut).rfind("checkpoint '" + cut.string() + "': truncated (", 0), 0u)
        << n << " bytes: " << error_of(cut);
  }
  io::write_file_atomic(cut, file + '\0');
  EXPECT_EQ(error_of(cut), "checkpoint '" + cut.string() + "': checksum mismatch");
}

// Single-byte damage: FNV-1a 64 changes with any one changed byte, so nothing slips through.
TEST_F(Checkpoint, EveryFlippedByteIsRefused) {
  const fs::path good = dir_ / "good.ckpt";
  io::write_checkpoint(good, small());
  const std::string file = io::read_file(good);
  const fs::path bad = dir_ / "bad.ckpt";
  const std::string prefix = "checkpoint '" + bad.string() + "': ";
  for (std::size_t at = 0; at < file.size(); ++at) {
    for (const int mask : {0x01, 0x80, 0xff}) {
      std::string damaged = file;
      damaged[at] = char(damaged[at] ^ mask);
      io::write_file_atomic(bad, damaged);
      const std::string what = error_of(bad);
      SCOPED_TRACE("byte " + std::to_string(at) + " ^ " + std::to_string(mask) + ": " + what);
      if (at < 12) {
        EXPECT_EQ(what, prefix + "not an rbcflow checkpoint");
      } else if (at < 16) {
        EXPECT_EQ(what.rfind(prefix + "format version ", 0), 0u);
      } else if (at < 24) {  // the size field: read as truncated when it grew
        EXPECT_TRUE(what == prefix + "checksum mismatch" ||
                    what.rfind(prefix + "truncated (", 0) == 0);
      } else {
        EXPECT_EQ(what, prefix + "checksum mismatch");
      }
    }
  }
}

TEST_F(Checkpoint, WrongMagicIsNotACheckpoint) {
  const fs::path path = dir_ / "case.toml";
  io::write_file_atomic(path, "[lattice]\nnx = 12\nny = 12\nnz = 12\n");
  EXPECT_EQ(error_of(path), "checkpoint '" + path.string() + "': not an rbcflow checkpoint");
  io::write_file_atomic(path, "X");  // short, but not the start of the magic
  EXPECT_EQ(error_of(path), "checkpoint '" + path.string() + "': not an rbcflow checkpoint");
}

TEST_F(Checkpoint, NewerFormatVersionIsNamed) {
  const fs::path path = dir_ / "v2.ckpt";
  io::write_checkpoint(path, small());
  std::string file = io::read_file(path);
  file[12] = 2;
  io::write_file_atomic(path, file);
  EXPECT_EQ(error_of(path),
            "checkpoint '" + path.string() + "': format version 2, this build reads 1");
}

// Damage that a checksum cannot see, as a faulty writer would leave it: refused, not half read.
TEST_F(Checkpoint, IntactButMalformedEntriesAreRefused) {
  io::Checkpoint cp;
  cp.integers["n"] = 5;
  const fs::path path = dir_ / "n.ckpt";
  io::write_checkpoint(path, cp);
  // Bytes 24 kind, 25 name_len, 29 "n", 30 data_len, 38 payload, 46 checksum.
  const std::string body = io::read_file(path).substr(0, 46);
  const auto reseal = [&](std::string b, bool fix_size) {
    const std::uint64_t size = b.size() + 8;
    if (fix_size) std::memcpy(b.data() + 16, &size, sizeof size);
    const std::uint64_t checksum = io::fnv1a64(b);
    b.append(reinterpret_cast<const char*>(&checksum), sizeof checksum);
    io::write_file_atomic(path, b);
    return error_of(path);
  };
  const std::string prefix = "checkpoint '" + path.string() + "': ";
  EXPECT_EQ(reseal(body, true), "no CheckpointError");
  std::string b = body;
  b[24] = 9;
  EXPECT_EQ(reseal(b, true), prefix + "unknown entry kind 9 (entry 'n' at byte 24)");
  b = body;
  b[28] = 0x7f;  // a name of 2 GiB
  EXPECT_EQ(reseal(b, true), prefix + "entry overruns the file at byte 29");
  b = body.substr(0, 38);
  b[30] = 0;
  EXPECT_EQ(reseal(b, true), prefix + "integer not 8 bytes (entry 'n' at byte 24)");
  b = body.substr(0, 42);
  b[24] = 1;
  b[30] = 4;
  EXPECT_EQ(reseal(b, true), prefix + "array size not a multiple of 8 (entry 'n' at byte 24)");
  EXPECT_EQ(reseal(body + body.substr(24), true), prefix + "duplicate name (entry 'n' at byte 46)");
  EXPECT_EQ(reseal(body + "\x03\0\0\0\0\0\0\0\0\0\0\0\0"s, false),
            prefix + "size field disagrees with the file size");
}

TEST_F(Checkpoint, AccessorsNameTheMissingEntry) {
  const io::Checkpoint cp = small();
  EXPECT_EQ(cp.integer("step"), 42);
  EXPECT_EQ(cp.array("phi").size(), 3u);
  EXPECT_EQ(cp.text("case"), "[lattice]\nnx = 4\n");
  const auto message = [](auto get) {
    try {
      (void)get();
    } catch (const io::CheckpointError& e) {
      return std::string(e.what());
    }
    return std::string("no CheckpointError");
  };
  EXPECT_EQ(message([&] { return cp.array("u"); }), "no array 'u' in the checkpoint");
  EXPECT_EQ(message([&] { return cp.integer("phi"); }), "no integer 'phi' in the checkpoint");
  const fs::path path = dir_ / "run.ckpt";
  io::write_checkpoint(path, cp);
  const io::Checkpoint back = io::read_checkpoint(path);
  EXPECT_EQ(message([&] { return back.text("version"); }),
            "no text 'version' in checkpoint '" + path.string() + "'");
}

TEST_F(Checkpoint, RewriteReplacesAndLeavesNoTemporary) {
  const fs::path path = dir_ / "run.ckpt";
  io::write_checkpoint(path, small());
  io::Checkpoint next;
  next.integers["step"] = 43;
  io::write_checkpoint(path, next);
  EXPECT_EQ(io::read_checkpoint(path).integers, next.integers);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

}  // namespace
