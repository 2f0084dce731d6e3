#pragma once
// Checkpoints for --restart: named arrays of doubles, integers and texts in one binary file that
// reads back bit for bit.
//
// Layout, all numbers little-endian (offsets in bytes):
//   0       magic     12 bytes "RBCFLOWCKPT\0"
//   12      version   uint32, 1
//   16      size      uint64, the length of the whole file
//   24      entries, one after the other up to the checksum, each
//             kind      uint8: 1 array of float64, 2 int64, 3 text (raw bytes, may hold NULs)
//             name_len  uint32, then the name's bytes (no terminator)
//             data_len  uint64, then the payload (8 bytes per double; 8 for an int64)
//   size-8  checksum  uint64, FNV-1a 64 of bytes [0, size - 8)
// Entries come as arrays, integers, texts, each kind sorted by name; a name is unique per kind.
// From Python: numpy.frombuffer(payload, "<f8"), int.from_bytes(payload, "little", signed=True).
#include <cstdint>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace io {

// A checkpoint that cannot be read or is not a complete, intact one of this format.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr std::uint32_t kCheckpointVersion = 1;

// What --restart needs to continue a run exactly.
struct Checkpoint {
  std::map<std::string, std::vector<double>> arrays;
  std::map<std::string, std::int64_t> integers;
  std::map<std::string, std::string> texts;  // e.g. the case as TOML, the version
  std::filesystem::path source;              // set by read_checkpoint; not written

  // These throw CheckpointError naming the entry (and the source, if any) when it is absent.
  const std::vector<double>& array(const std::string& name) const;
  std::int64_t integer(const std::string& name) const;
  const std::string& text(const std::string& name) const;
};

// Through write_file_atomic: an old checkpoint is only ever replaced by a complete new one.
// Throws OutputError when the file cannot be written, CheckpointError on a big-endian host.
void write_checkpoint(const std::filesystem::path& path, const Checkpoint& cp);
// Throws CheckpointError, one line naming the file and what is wrong, for anything but a
// complete, intact checkpoint of this format version.
Checkpoint read_checkpoint(const std::filesystem::path& path);

// The checksum of the layout above (FNV-1a, 64 bits).
std::uint64_t fnv1a64(std::string_view bytes);

}  // namespace io
