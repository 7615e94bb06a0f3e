// Read-only query and CSV export of a campaign store.
#include "sinter/campaign/export.hpp"

#include <filesystem>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "sinter/campaign/store.hpp"
#include "sinter/configuration.hpp"

namespace fs = std::filesystem;

namespace sinter::campaign {

namespace {
std::string cell(const Statement& st, int c) {
  switch (st.type(c)) {
    case SQLITE_NULL: return "";
    case SQLITE_INTEGER: return std::to_string(st.int64(c));
    case SQLITE_FLOAT: return fmt::format("{}", st.real(c));  // shortest round-trip form
    default: return st.text(c);
  }
}
std::string tsv_field(std::string s) {
  for (char& ch : s)
    if (ch == '\t' || ch == '\n' || ch == '\r') ch = ' ';
  return s;
}
}  // namespace

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string r = "\"";
  for (char c : s) {
    if (c == '"') r += '"';
    r += c;
  }
  return r + "\"";
}

long run_query(const std::string& db_path, const std::string& sql, std::ostream& out,
               QueryFormat format) {
  Db db = Db::open(db_path, OpenMode::read_only);
  auto quote = [&](const std::string& s) {
    return format == QueryFormat::csv ? csv_field(s) : tsv_field(s);
  };
  const char* sep = format == QueryFormat::csv ? "," : "\t";
  std::optional<Statement> st;
  try {
    st.emplace(db.handle(), sql, db_path);
  } catch (const std::exception& e) {
    throw InputError(fmt::format("{}: query rejected: {}", db_path, sqlite3_errmsg(db.handle())));
  }
  for (int c = 0; c < st->columns(); ++c) out << (c ? sep : "") << quote(st->column_name(c));
  if (st->columns() > 0) out << "\n";
  long rows = 0;
  try {
    while (st->step()) {
      for (int c = 0; c < st->columns(); ++c) out << (c ? sep : "") << quote(cell(*st, c));
      out << "\n";
      ++rows;
    }
  } catch (const std::exception&) {
    throw InputError(fmt::format("{}: query failed: {}", db_path, sqlite3_errmsg(db.handle())));
  }
  return rows;
}

std::vector<std::string> export_csv(const std::string& db_path, const std::string& out_dir,
                                    const std::vector<std::string>& views_in) {
  static const std::vector<std::string> all = {"runs",       "curves",   "summaries",
                                               "provenance", "packings", "attempts"};
  const auto& views = views_in.empty() ? all : views_in;
  const std::set<std::string> known(all.begin(), all.end());
  for (const auto& v : views)
    if (!known.count(v))
      throw InputError(fmt::format("unknown view '{}' (known: runs, curves, summaries, "
                                   "provenance, packings, attempts)", v));
  Db db = Db::open(db_path, OpenMode::read_only);
  // Read everything first, in one snapshot, then write: a failure leaves out_dir untouched.
  std::vector<std::pair<std::string, std::string>> files;
  db.read([&] {
    for (const auto& v : views) {
      std::ostringstream s;
      auto st = db.prepare(fmt::format("SELECT * FROM {}", v));
      for (int c = 0; c < st.columns(); ++c) s << (c ? "," : "") << csv_field(st.column_name(c));
      s << "\n";
      while (st.step()) {
        for (int c = 0; c < st.columns(); ++c) s << (c ? "," : "") << csv_field(cell(st, c));
        s << "\n";
      }
      files.emplace_back((fs::path(out_dir) / (v + ".csv")).string(), s.str());
    }
  });
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create directory ({})", out_dir, ec.message()));
  std::vector<std::string> written;
  for (const auto& [path, text] : files) {
    write_file_atomic(path, text);
    written.push_back(path);
  }
  return written;
}

}  // namespace sinter::campaign
