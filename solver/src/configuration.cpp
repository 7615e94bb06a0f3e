// Configuration files: binary .sinp and extended XYZ (docs/formats.md).
#include "sinter/configuration.hpp"

#include "sinter/binary_io.hpp"
#include "sinter/text.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace sinter {
namespace {

static_assert(std::endian::native == std::endian::little, "the .sinp format is written little-endian");

constexpr char kMagic[8] = {'S', 'I', 'N', 'T', 'E', 'R', 'P', 'K'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kDigest = 32;

template <class T>
void put(std::string& b, T v) {
  char tmp[sizeof(T)];
  std::memcpy(tmp, &v, sizeof(T));
  b.append(tmp, sizeof(T));
}
void put_str(std::string& b, const std::string& s) {
  put<std::uint32_t>(b, static_cast<std::uint32_t>(s.size()));
  b += s;
}

// Bounds-checked reader over the file bytes; errors name the file and the offset.
struct Reader {
  const std::string& b;
  std::size_t pos;
  std::size_t end;
  const std::string& path;
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(path + ": " + what + " (at byte " + std::to_string(pos) + ")");
  }
  void need(std::size_t n, const char* what) {
    if (n > end - pos) fail(std::string("truncated: ") + what + " runs past the end of the data");
  }
  template <class T>
  T get(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, b.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  std::string get_str(const char* what) {
    const auto n = get<std::uint32_t>(what);
    need(n, what);
    std::string s = b.substr(pos, n);
    pos += n;
    return s;
  }
};

std::string fmt(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest text that reads back exactly
  return std::string(buf, r.ptr);
}

Configuration parse_binary(const std::string& b, const std::string& path) {
  if (b.size() < sizeof kMagic + kDigest)
    throw InputError(path + ": truncated .sinp file (" + std::to_string(b.size()) + " bytes)");
  const std::size_t body = b.size() - kDigest;
  if (sha256_bytes(b.data(), body) != b.substr(body))
    throw InputError(path + ": SHA-256 checksum mismatch: the file is corrupt or truncated");
  Reader r{b, sizeof kMagic, body, path};
  const auto version = r.get<std::uint32_t>("version");
  if (version != kVersion)
    r.fail("unsupported .sinp version " + std::to_string(version) + " (this build reads " +
           std::to_string(kVersion) + ")");
  r.get<std::uint32_t>("flags");
  const auto n = r.get<std::uint64_t>("particle count");
  // 32 bytes per particle at least: refuse counts the file cannot hold before allocating.
  if (n > (body - r.pos) / 32) r.fail("particle count " + std::to_string(n) + " exceeds the file size");
  if (n > kMaxParticles) r.fail("particle count " + std::to_string(n) + " exceeds the limit of " + std::to_string(kMaxParticles));
  Configuration c;
  c.box_m = r.get<double>("box");
  c.position_m.resize(n);
  c.radius_m.resize(n);
  for (auto& p : c.position_m)
    for (int k = 0; k < 3; ++k) p[k] = r.get<double>("positions");
  for (auto& x : c.radius_m) x = r.get<double>("radii");
  const auto ns = r.get<std::uint64_t>("species count");
  if (ns != 0 && ns != n) r.fail("species count " + std::to_string(ns) + " is neither 0 nor N");
  c.species.resize(ns);
  for (auto& s : c.species) s = r.get_str("species");
  const auto nm = r.get<std::uint64_t>("metadata count");
  if (nm > (body - r.pos) / 8) r.fail("metadata count exceeds the file size");
  for (std::uint64_t k = 0; k < nm; ++k) {
    std::string key = r.get_str("metadata key");
    c.meta[key] = r.get_str("metadata value");
  }
  if (r.pos != body) r.fail("unexpected bytes after the metadata");
  c.validate(path);
  return c;
}

// Extended XYZ comment line: key=value pairs, values optionally in double quotes.
std::map<std::string, std::string> parse_comment(const std::string& line, const std::string& path) {
  std::map<std::string, std::string> kv;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i >= line.size()) break;
    const std::size_t k0 = i;
    while (i < line.size() && line[i] != '=' && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    std::string key = line.substr(k0, i - k0);
    if (i >= line.size() || line[i] != '=')
      throw InputError(path + ": line 2: expected key=value, found '" + key + "'");
    ++i;
    std::string val;
    if (i < line.size() && line[i] == '"') {
      ++i;
      while (i < line.size() && line[i] != '"') {
        if (line[i] == '\\' && i + 1 < line.size()) ++i;
        val += line[i++];
      }
      if (i >= line.size()) throw InputError(path + ": line 2: unterminated quote in value of " + key);
      ++i;
    } else {
      while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) val += line[i++];
    }
    kv[key] = val;
  }
  return kv;
}

double parse_double(const std::string& s, const std::string& where) {
  double v = 0;
  const char* b = s.data();
  const char* e = b + s.size();
  auto r = std::from_chars(b, e, v);
  if (r.ec != std::errc() || r.ptr != e) throw InputError(where + ": '" + s + "' is not a number");
  return v;
}

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string t; in >> t;) out.push_back(t);
  return out;
}

Configuration parse_xyz(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) throw InputError(path + ": empty file");
  const auto first = split_ws(line);
  long long n = -1;
  if (first.size() == 1) {
    auto r = std::from_chars(first[0].data(), first[0].data() + first[0].size(), n);
    if (r.ec != std::errc() || r.ptr != first[0].data() + first[0].size()) n = -1;
  }
  if (n < 0)
    throw InputError(path + ": not a configuration file: neither the .sinp magic nor an extended XYZ "
                            "particle count on line 1");
  // Refused before allocating: each particle line needs at least 8 bytes ("0 0 0 1\n").
  if (std::uint64_t(n) > kMaxParticles || std::uint64_t(n) > text.size() / 8)
    throw InputError(path + ": line 1: particle count " + std::to_string(n) + " exceeds " +
                     (std::uint64_t(n) > kMaxParticles ? "the limit of " + std::to_string(kMaxParticles)
                                                        : std::string("what the file can hold")));
  if (!std::getline(in, line)) throw InputError(path + ": truncated: missing line 2 (the XYZ comment line)");
  auto kv = parse_comment(line, path);
  Configuration c;
  const auto lat = kv.find("Lattice");
  if (lat == kv.end()) throw InputError(path + ": line 2: no Lattice=\"...\" (a periodic box is required)");
  const auto lv = split_ws(lat->second);
  if (lv.size() != 9) throw InputError(path + ": line 2: Lattice must have 9 numbers");
  double m[9];
  for (int k = 0; k < 9; ++k) m[k] = parse_double(lv[k], path + ": line 2: Lattice");
  if (m[1] != 0 || m[2] != 0 || m[3] != 0 || m[5] != 0 || m[6] != 0 || m[7] != 0 || m[0] != m[4] || m[0] != m[8])
    throw InputError(path + ": line 2: only cubic boxes are supported (Lattice=\"L 0 0 0 L 0 0 0 L\")");
  c.box_m = m[0];
  const auto pr = kv.find("Properties");
  if (pr == kv.end()) throw InputError(path + ": line 2: no Properties=...");
  // Columns: name:type:count triples; pos:R:3 and radius:R:1 required, species:S:1 optional.
  std::vector<std::string> parts;
  {
    std::string t;
    std::istringstream ps(pr->second);
    while (std::getline(ps, t, ':')) parts.push_back(t);
  }
  if (parts.size() % 3 != 0) throw InputError(path + ": line 2: Properties must be name:type:count triples");
  int col = 0, col_pos = -1, col_rad = -1, col_sp = -1;
  for (std::size_t k = 0; k < parts.size(); k += 3) {
    int cnt = 0;
    auto r = std::from_chars(parts[k + 2].data(), parts[k + 2].data() + parts[k + 2].size(), cnt);
    if (r.ec != std::errc() || cnt < 1) throw InputError(path + ": line 2: bad column count in Properties");
    const std::string& name = parts[k];
    if (name == "pos" && parts[k + 1] == "R" && cnt == 3) col_pos = col;
    if (name == "radius" && parts[k + 1] == "R" && cnt == 1) col_rad = col;
    if (name == "species" && parts[k + 1] == "S" && cnt == 1) col_sp = col;
    col += cnt;
  }
  if (col_pos < 0 || col_rad < 0)
    throw InputError(path + ": line 2: Properties must include pos:R:3 and radius:R:1");
  for (auto& [k, v] : kv)
    if (k != "Lattice" && k != "Properties" && k != "pbc") c.meta[k] = v;
  c.position_m.resize(n);
  c.radius_m.resize(n);
  if (col_sp >= 0) c.species.resize(n);
  for (long long i = 0; i < n; ++i) {
    const std::string where = path + ": line " + std::to_string(i + 3);
    if (!std::getline(in, line))
      throw InputError(path + ": truncated: expected " + std::to_string(n) + " particle lines, found " +
                       std::to_string(i));
    const auto t = split_ws(line);
    if (static_cast<int>(t.size()) != col)
      throw InputError(where + ": expected " + std::to_string(col) + " columns, found " + std::to_string(t.size()));
    for (int k = 0; k < 3; ++k) c.position_m[i][k] = parse_double(t[col_pos + k], where);
    c.radius_m[i] = parse_double(t[col_rad], where);
    if (col_sp >= 0) c.species[i] = t[col_sp];
  }
  while (std::getline(in, line))
    if (!split_ws(line).empty()) throw InputError(path + ": unexpected text after the last particle line");
  c.validate(path);
  return c;
}

bool quote_needed(const std::string& v) {
  if (v.empty()) return true;
  for (char ch : v)
    if (std::isspace(static_cast<unsigned char>(ch)) || ch == '"' || ch == '=' || ch == '\\') return true;
  return false;
}

bool valid_key(const std::string& k) {
  if (k.empty()) return false;
  for (char ch : k)
    if (std::isspace(static_cast<unsigned char>(ch)) || ch == '"' || ch == '=' || ch == '\\') return false;
  return true;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

double Configuration::solid_volume_m3() const {
  double v = 0;
  for (double r : radius_m) v += 4.0 / 3.0 * kPi * r * r * r;
  return v;
}

double Configuration::density() const { return solid_volume_m3() / (box_m * box_m * box_m); }

void Configuration::validate(const std::string& where) const {
  if (!(box_m > 0) || !std::isfinite(box_m)) throw InputError(where + ": box edge must be positive and finite");
  if (position_m.size() != radius_m.size())
    throw InputError(where + ": " + std::to_string(position_m.size()) + " positions but " +
                     std::to_string(radius_m.size()) + " radii");
  if (!species.empty() && species.size() != radius_m.size())
    throw InputError(where + ": species count differs from the particle count");
  for (std::size_t i = 0; i < radius_m.size(); ++i) {
    if (!(radius_m[i] > 0) || !std::isfinite(radius_m[i]))
      throw InputError(where + ": radius of particle " + std::to_string(i) + " is not positive and finite");
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(position_m[i][k]))
        throw InputError(where + ": position of particle " + std::to_string(i) + " is not finite");
  }
  for (const auto& s : species)
    if (s.empty() || !valid_key(s)) throw InputError(where + ": species names must be non-empty words");
}

void write_file_atomic(const std::string& path, const std::string& bytes) {
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  std::string tmpl = path + ".tmp.XXXXXX";
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) throw_io_error(path + ": cannot create a temporary file beside it", errno);
  auto fail = [&](const char* what) {
    const int e = errno;
    ::close(fd);
    ::unlink(tmpl.c_str());
    throw_io_error(path + ": " + what, e);
  };
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + off, bytes.size() - off);
    if (w < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    off += static_cast<std::size_t>(w);
  }
  if (::fchmod(fd, 0644) != 0) fail("chmod failed");
  if (::fsync(fd) != 0) fail("fsync failed");
  if (::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmpl.c_str());
    throw_io_error(path + ": close failed", e);
  }
  if (::rename(tmpl.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmpl.c_str());
    throw_io_error(path + ": rename into place failed", e);
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {  // make the rename durable; best effort
    ::fsync(dfd);
    ::close(dfd);
  }
}

void write_configuration_binary(const Configuration& c, const std::string& path) {
  c.validate(path);
  std::string b;
  b.reserve(64 + 32 * c.size());
  b.append(kMagic, sizeof kMagic);
  put<std::uint32_t>(b, kVersion);
  put<std::uint32_t>(b, 0);  // flags, reserved
  put<std::uint64_t>(b, c.size());
  put<double>(b, c.box_m);
  for (const auto& p : c.position_m)
    for (int k = 0; k < 3; ++k) put<double>(b, p[k]);
  for (double r : c.radius_m) put<double>(b, r);
  put<std::uint64_t>(b, c.species.size());
  for (const auto& s : c.species) put_str(b, s);
  put<std::uint64_t>(b, c.meta.size());
  for (const auto& [k, v] : c.meta) {
    put_str(b, k);
    put_str(b, v);
  }
  b += sha256_bytes(b.data(), b.size());
  write_file_atomic(path, b);
}

void write_configuration_xyz(const Configuration& c, const std::string& path) {
  c.validate(path);
  std::string o;
  o.reserve(96 * (c.size() + 1));
  o += std::to_string(c.size()) + "\n";
  const std::string L = fmt(c.box_m);
  o += "Lattice=\"" + L + " 0 0 0 " + L + " 0 0 0 " + L + "\" Properties=species:S:1:pos:R:3:radius:R:1 pbc=\"T T T\"";
  for (const auto& [k, v] : c.meta) {
    if (!valid_key(k) || k == "Lattice" || k == "Properties" || k == "pbc")
      throw InputError(path + ": metadata key '" + k + "' cannot be written to extended XYZ");
    if (v.find('\n') != std::string::npos)
      throw InputError(path + ": metadata value of '" + k + "' contains a newline");
    o += " " + k + "=";
    o += quote_needed(v) ? backslash_quoted(v) : v;
  }
  o += "\n";
  for (std::size_t i = 0; i < c.size(); ++i) {
    o += c.species.empty() ? std::string("A") : c.species[i];
    for (int k = 0; k < 3; ++k) o += " " + fmt(c.position_m[i][k]);
    o += " " + fmt(c.radius_m[i]) + "\n";
  }
  write_file_atomic(path, o);
}

void write_configuration(const Configuration& c, const std::string& path) {
  if (ends_with(path, ".sinp"))
    write_configuration_binary(c, path);
  else if (ends_with(path, ".xyz"))
    write_configuration_xyz(c, path);
  else
    throw InputError(path + ": unknown configuration file extension (expected .sinp or .xyz)");
}

Configuration parse_configuration(const std::string& b, const std::string& path) {
  if (b.size() >= sizeof kMagic && std::memcmp(b.data(), kMagic, sizeof kMagic) == 0) return parse_binary(b, path);
  if (b.find('\0') != std::string::npos)
    throw InputError(path + ": not a configuration file (binary data without the .sinp magic)");
  return parse_xyz(b, path);
}

Configuration read_configuration(const std::string& path) {
  return parse_configuration(read_file_bytes(path, kMaxPackingFileBytes, "packing file"), path);
}

}  // namespace sinter
