#pragma once
// Read-only access for users: ad-hoc SQL, CSV export, figures. None of these ever writes the db.
#include <ostream>
#include <string>
#include <vector>

namespace sinter::campaign {

enum class QueryFormat { tsv, csv };
// Runs `sql` on a read-only connection (SQLITE_OPEN_READONLY + query_only) and prints a header
// and the rows. Returns the number of rows. Throws naming the db on errors (including writes).
long run_query(const std::string& db_path, const std::string& sql, std::ostream& out,
               QueryFormat format = QueryFormat::tsv);

// Writes <out_dir>/<view>.csv for each view (default: runs, curves, summaries, provenance,
// packings, attempts), each atomically. Returns the files written.
std::vector<std::string> export_csv(const std::string& db_path, const std::string& out_dir,
                                    const std::vector<std::string>& views = {});

// RFC 4180 field quoting (exposed for tests).
std::string csv_field(const std::string& s);

}  // namespace sinter::campaign
