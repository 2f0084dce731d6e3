#include "io/checkpoint.hpp"

#include <bit>
#include <cstring>
#include <fstream>
#include <system_error>

#include "io/files.hpp"

namespace io {
namespace {

constexpr std::string_view kMagic{"RBCFLOWCKPT\0", 12};
constexpr std::size_t kVersionEnd = 16;  // magic, version
constexpr std::size_t kHeaderSize = 24;  // magic, version, size
constexpr std::size_t kEntryHead = 13;   // kind, name_len, data_len
constexpr std::size_t kChecksumSize = 8;
enum Kind : std::uint8_t { kArray = 1, kInteger = 2, kText = 3 };

// The file format is little-endian and values are copied as they lie in memory.
void require_little_endian() {
  if (std::endian::native != std::endian::little) {
    throw CheckpointError("checkpoints are little-endian and this host is not");
  }
}

CheckpointError error(const std::filesystem::path& path, const std::string& what) {
  return CheckpointError("checkpoint '" + path.string() + "': " + what);
}

template <class T>
std::string_view raw(const T& v) {
  return {reinterpret_cast<const char*>(&v), sizeof v};
}

template <class T>
T get(std::string_view bytes, std::size_t at) {  // the caller checked the bounds
  T v;
  std::memcpy(&v, bytes.data() + at, sizeof v);
  return v;
}

// Calls f(kind, name, payload) for every entry, in file order.
template <class F>
void for_each_entry(const Checkpoint& cp, F f) {
  for (const auto& [name, v] : cp.arrays) {
    f(kArray, name,
      std::string_view(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(double)));
  }
  for (const auto& [name, v] : cp.integers) {
    f(kInteger, name, raw(v));
  }
  for (const auto& [name, v] : cp.texts) {
    f(kText, name, std::string_view(v));
  }
}

std::string read_bytes(const std::filesystem::path& path) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw error(path, "cannot be read (" + ec.message() + ")");
  std::string bytes(size, '\0');
  std::ifstream in(path, std::ios::binary);
  in.read(bytes.data(), std::streamsize(size));
  if (!in || std::uintmax_t(in.gcount()) != size) throw error(path, "cannot be read");
  return bytes;
}

template <class Map>
const typename Map::mapped_type& find(const Map& entries, const std::string& name, const char* kind,
                                      const std::filesystem::path& source) {
  const auto it = entries.find(name);
  if (it == entries.end()) {
    throw CheckpointError(
        "no " + std::string(kind) + " '" + name + "' in " +
        (source.empty() ? "the checkpoint" : "checkpoint '" + source.string() + "'"));
  }
  return it->second;
}

}  // namespace

const std::vector<double>& Checkpoint::array(const std::string& name) const {
  return find(arrays, name, "array", source);
}

std::int64_t Checkpoint::integer(const std::string& name) const {
  return find(integers, name, "integer", source);
}

const std::string& Checkpoint::text(const std::string& name) const {
  return find(texts, name, "text", source);
}

std::uint64_t fnv1a64(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325u;
  for (const char c : bytes) {
    h = (h ^ std::uint8_t(c)) * 0x100000001b3u;
  }
  return h;
}

void write_checkpoint(const std::filesystem::path& path, const Checkpoint& cp) {
  require_little_endian();
  std::uint64_t size = kHeaderSize + kChecksumSize;
  for_each_entry(cp, [&](Kind, const std::string& name, std::string_view data) {
    size += kEntryHead + name.size() + data.size();
  });
  std::string out;
  out.reserve(size);
  out += kMagic;
  out += raw(kCheckpointVersion);
  out += raw(size);
  for_each_entry(cp, [&](Kind kind, const std::string& name, std::string_view data) {
    out += raw(kind);
    out += raw(std::uint32_t(name.size()));
    out += name;
    out += raw(std::uint64_t(data.size()));
    out += data;
  });
  out += raw(fnv1a64(out));
  write_file_atomic(path, out);
}

Checkpoint read_checkpoint(const std::filesystem::path& path) {
  require_little_endian();
  const std::string file = read_bytes(path);
  const std::string_view bytes = file;
  const auto truncated = [&](const std::string& of) {
    return error(path, "truncated (" + std::to_string(bytes.size()) + of + " bytes)");
  };
  // A prefix of the magic is a checkpoint cut short, anything else is some other file.
  if (bytes.substr(0, kMagic.size()) != kMagic.substr(0, bytes.size())) {
    throw error(path, "not an rbcflow checkpoint");
  }
  if (bytes.size() < kVersionEnd) throw truncated("");
  // Before the checksum: a newer format may place or compute it differently.
  const auto version = get<std::uint32_t>(bytes, kMagic.size());
  if (version != kCheckpointVersion) {
    throw error(path, "format version " + std::to_string(version) + ", this build reads " +
                          std::to_string(kCheckpointVersion));
  }
  if (bytes.size() < kHeaderSize + kChecksumSize) throw truncated("");
  const std::size_t end = bytes.size() - kChecksumSize;
  const auto declared = get<std::uint64_t>(bytes, kVersionEnd);
  if (fnv1a64(bytes.substr(0, end)) != get<std::uint64_t>(bytes, end)) {
    if (declared > bytes.size()) throw truncated(" of " + std::to_string(declared));
    throw error(path, "checksum mismatch");
  }
  // An intact file from a faulty writer: still refused rather than half read.
  if (declared != bytes.size()) throw error(path, "size field disagrees with the file size");

  Checkpoint cp;
  cp.source = path;
  std::size_t at = kHeaderSize;
  const auto take = [&](std::size_t count) {
    if (count > end - at) {
      throw error(path, "entry overruns the file at byte " + std::to_string(at));
    }
    at += count;
    return bytes.substr(at - count, count);
  };
  while (at < end) {
    const std::size_t start = at;
    const auto kind = get<std::uint8_t>(take(1), 0);
    const std::string name(take(get<std::uint32_t>(take(4), 0)));
    const std::string_view data = take(get<std::uint64_t>(take(8), 0));
    const auto bad = [&](const std::string& what) {
      return error(path, what + " (entry '" + name + "' at byte " + std::to_string(start) + ")");
    };
    bool fresh = false;
    switch (kind) {
      case kArray: {
        if (data.size() % sizeof(double) != 0) throw bad("array size not a multiple of 8");
        std::vector<double> v(data.size() / sizeof(double));
        if (!v.empty()) std::memcpy(v.data(), data.data(), data.size());
        fresh = cp.arrays.emplace(name, std::move(v)).second;
        break;
      }
      case kInteger:
        if (data.size() != sizeof(std::int64_t)) throw bad("integer not 8 bytes");
        fresh = cp.integers.emplace(name, get<std::int64_t>(data, 0)).second;
        break;
      case kText:
        fresh = cp.texts.emplace(name, data).second;
        break;
      default:
        throw bad("unknown entry kind " + std::to_string(kind));
    }
    if (!fresh) throw bad("duplicate name");
  }
  return cp;
}

}  // namespace io
