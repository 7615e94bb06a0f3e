#pragma once
// Little helpers for the project's binary files (checkpoints, packings): append/read trivially
// copyable values with bounds checks, and a SHA-256 trailer (OpenSSL) over the payload.
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "sinter/types.hpp"

namespace sinter {

// Plain data: copied as bytes (Eigen fixed vectors and pairs of ints qualify, though not
// "trivially copyable" by the letter of the standard).
template <class T>
inline constexpr bool kBytewise = std::is_standard_layout_v<T> && std::is_trivially_destructible_v<T>;

// SHA-256 (OpenSSL), the one implementation: checkpoints, packings, ids, file digests.
std::string sha256_bytes(const char* data, std::size_t size);  // 32 raw bytes
std::string sha256_bytes(const std::string& data);
std::string sha256_hex(const std::string& data);  // 64 lowercase hex digits

class ByteWriter {
 public:
  template <class T> void put(const T& v) {
    static_assert(kBytewise<T>);
    buf_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  template <class T> void put_vector(const std::vector<T>& v) {
    static_assert(kBytewise<T>);
    put<std::uint64_t>(v.size());
    if (!v.empty()) buf_.append(reinterpret_cast<const char*>(v.data()), sizeof(T) * v.size());
  }
  void put_string(const std::string& s) {
    put<std::uint64_t>(s.size());
    buf_ += s;
  }
  // Appends SHA-256 of everything written so far and returns the bytes.
  std::string finish_with_checksum() { return buf_ + sha256_bytes(buf_); }
  const std::string& bytes() const { return buf_; }

 private:
  std::string buf_;
};

class ByteReader {
 public:
  // Verifies and strips the SHA-256 trailer; throws InputError naming `what` on mismatch.
  ByteReader(std::string data, std::string what, bool has_checksum = true);
  template <class T> T get() {
    static_assert(kBytewise<T>);
    need(sizeof(T));
    T v{};
    std::memcpy(static_cast<void*>(&v), data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  template <class T> std::vector<T> get_vector(std::uint64_t max_count = 1ull << 34) {
    const auto n = get<std::uint64_t>();
    if (n > max_count || n > (data_.size() - pos_) / std::max<std::size_t>(1, sizeof(T)))
      throw InputError(what_ + ": truncated or corrupt (vector length " + std::to_string(n) + ")");
    std::vector<T> v(n);
    if (n) std::memcpy(static_cast<void*>(v.data()), data_.data() + pos_, sizeof(T) * n);
    pos_ += sizeof(T) * n;
    return v;
  }
  std::string get_string() {
    const auto n = get<std::uint64_t>();
    need(n);
    std::string s = data_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  bool at_end() const { return pos_ == data_.size(); }
  const std::string& what() const { return what_; }

 private:
  void need(std::size_t n) const {
    if (n > data_.size() - pos_) throw InputError(what_ + ": truncated (unexpected end of data)");
  }
  std::string data_, what_;
  std::size_t pos_ = 0;
};

// Limits on what the readers accept (bytes). A file over its limit is refused before it is read
// to the end, so a wrong path (/dev/zero, a huge log) cannot exhaust memory.
inline constexpr std::uint64_t kMaxJsonFileBytes = 16ull << 20;     // study, parameters, progress, schemas, tables
inline constexpr std::uint64_t kMaxResultFileBytes = 1ull << 30;    // a child's result.json
inline constexpr std::uint64_t kMaxPackingFileBytes = 16ull << 30;  // .sinp / extended XYZ
inline constexpr std::uint64_t kMaxCheckpointBytes = 64ull << 30;   // checkpoints
// Particle count of a packing: as the parameters allow (n_particles <= 1e8).
inline constexpr std::uint64_t kMaxParticles = 100000000;

// Reads a whole file (regular file, pipe, device); throws InputError naming the file when it
// cannot be read or is larger than `max_bytes` ("<path>: larger than the limit of N bytes for
// a <kind>").
std::string read_file_bytes(const std::string& path, std::uint64_t max_bytes = kMaxCheckpointBytes,
                            const char* kind = "checkpoint");

// ENOSPC, EDQUOT, EFBIG (ulimit -f), ENOMEM, EMFILE, ENFILE: the resource failures.
bool is_resource_errno(int err);
// Throws "<message> (<strerror(err)>)" as ResourceError for a resource errno, else InputError.
[[noreturn]] void throw_io_error(const std::string& message, int err);

}  // namespace sinter
