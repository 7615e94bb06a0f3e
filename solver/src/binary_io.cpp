#include "sinter/binary_io.hpp"

#include <openssl/evp.h>

#include <fstream>
#include <sstream>

namespace sinter {

std::string sha256_bytes(const std::string& data) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (!EVP_Digest(data.data(), data.size(), md, &len, EVP_sha256(), nullptr))
    throw std::runtime_error("SHA-256 failed (OpenSSL)");
  return std::string(reinterpret_cast<const char*>(md), len);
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

std::string read_file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path + ": read error");
  return ss.str();
}

}  // namespace sinter
