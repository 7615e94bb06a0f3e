#include "sinter/binary_io.hpp"

#include <openssl/evp.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>

namespace sinter {

std::string sha256_bytes(const char* data, std::size_t size) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (!EVP_Digest(data, size, md, &len, EVP_sha256(), nullptr) || len != 32)
    throw std::runtime_error("SHA-256 failed (OpenSSL)");
  return std::string(reinterpret_cast<const char*>(md), len);
}

std::string sha256_bytes(const std::string& data) { return sha256_bytes(data.data(), data.size()); }

std::string sha256_hex(const std::string& data) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned char c : sha256_bytes(data)) {
    out += hex[c >> 4];
    out += hex[c & 15];
  }
  return out;
}

ByteReader::ByteReader(std::string data, std::string what, bool has_checksum)
    : data_(std::move(data)), what_(std::move(what)) {
  if (!has_checksum) return;
  if (data_.size() < 32) throw InputError(what_ + ": truncated (shorter than its checksum)");
  const std::string body = data_.substr(0, data_.size() - 32);
  if (sha256_bytes(body) != data_.substr(data_.size() - 32))
    throw InputError(what_ + ": checksum mismatch (file corrupt or truncated)");
  data_ = body;
}

bool is_resource_errno(int err) {
  return err == ENOSPC || err == EDQUOT || err == EFBIG || err == ENOMEM || err == EMFILE ||
         err == ENFILE;
}

void throw_io_error(const std::string& message, int err) {
  const std::string text = message + " (" + std::strerror(err) + ")";
  if (is_resource_errno(err)) throw ResourceError(text);
  throw InputError(text);
}

std::string read_file_bytes(const std::string& path, std::uint64_t max_bytes, const char* kind) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw_io_error(path + ": cannot open for reading", errno);
  auto too_large = [&] {
    return InputError(path + ": larger than the limit of " + std::to_string(max_bytes) +
                      " bytes for a " + kind);
  };
  struct stat st{};
  if (::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && std::uint64_t(st.st_size) > max_bytes)
    throw too_large();
  // Chunked with a running total rather than trusting the size: pipes and devices have none.
  std::string out;
  char buf[1 << 16];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    if (out.size() + std::uint64_t(in.gcount()) > max_bytes) throw too_large();
    out.append(buf, std::size_t(in.gcount()));
  }
  if (in.bad()) throw_io_error(path + ": read error", errno);
  return out;
}

}  // namespace sinter
