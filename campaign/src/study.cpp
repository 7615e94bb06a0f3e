// Studies: validation (schema, then meaning) and expansion into packings and runs.
// Precedence of run parameters: defaults < "base" < axis values < matching "overrides" (in order).
#include <algorithm>
#include <filesystem>
#include <map>
#include <sstream>

#include "json_reader.hpp"
#include "sinter/campaign/study.hpp"
#include "sinter/binary_io.hpp"
#include "sinter/tables.hpp"
#include "study_document.hpp"

namespace sinter::campaign {

namespace detail {
void read_simulation_params(const nlohmann::json& j, const std::string& where,
                            const std::string& pointer, SimulationParams& p);
void check_simulation_params(const SimulationParams& p, const std::string& where,
                             const std::string& pointer);
}  // namespace detail

namespace {

using detail::fail;
using detail::JsonError;
using detail::ObjectReader;
using detail::pointer_append;
using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

enum class AxisKind { setup, z0, run };

struct Axis {
  std::string name;
  AxisKind kind = AxisKind::run;
  std::vector<std::string> path;  // params path of a run axis
  json values;                    // array
  std::string pointer;            // of its value array in the file
};

// A value array as read from the file keeps the file's key order in objects; compare as json.
std::size_t find_value(const json& values, const json& v) {
  for (std::size_t i = 0; i < values.size(); ++i)
    if (values[i] == v) return i;
  return values.size();
}

std::string values_text(const json& values) {
  std::string s;
  for (std::size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + values[i].dump();
  return s;
}

std::vector<std::string> split_path(const std::string& name) {
  std::vector<std::string> out;
  std::stringstream ss(name);
  std::string tok;
  while (std::getline(ss, tok, '.')) out.push_back(tok);
  return out;
}

json nest(const std::vector<std::string>& path, const json& value) {
  json j = value;
  for (auto it = path.rbegin(); it != path.rend(); ++it) j = json{{*it, j}};
  return j;
}

std::string path_pointer(const std::vector<std::string>& path) {
  std::string p;
  for (const auto& t : path) p = pointer_append(p, t);
  return p;
}

// Objects merge key by key; anything else (numbers, strings, arrays) is replaced.
void merge_into(json& dst, const json& src) {
  if (dst.is_object() && src.is_object()) {
    for (const auto& [k, v] : src.items()) merge_into(dst[k], v);
  } else {
    dst = src;
  }
}

// An error found at `from` + suffix inside a copied value is re-reported at `to` + suffix.
[[noreturn]] void relocate(const JsonError& e, const std::string& from, const std::string& to) {
  std::string p = e.pointer;
  if (p.compare(0, from.size(), from) == 0) p = to + p.substr(from.size());
  throw JsonError(e.where, p, e.detail);
}

class StudyBuilder {
 public:
  StudyBuilder(const ojson& doc, std::string where, std::filesystem::path base_dir)
      : doc_(doc), where_(std::move(where)), base_dir_(std::move(base_dir)) {}

  Study build() {
    Study s;
    s.document = json(doc_);
    s.name = doc_.at("name").get<std::string>();
    read_top_level();
    read_setups();
    read_axes();
    read_zip();
    read_exclusions();
    read_overrides();
    expand(s);
    return s;
  }

 private:
  const ojson& doc_;
  std::string where_;
  std::filesystem::path base_dir_;  // relative packing files are found from here
  std::uint64_t seed_ = 1;
  long replicates_ = 1;
  json base_ = json::object();
  PackingParams packing_common_;
  std::vector<std::pair<std::string, PackingParams>> setups_;
  struct FileSetup {
    std::string path, sha256;
  };
  std::map<std::string, FileSetup> file_setups_;  // setups read from a packing file, by name
  std::vector<Axis> axes_;
  std::vector<std::vector<std::size_t>> factors_;  // axis indices varying together
  struct Condition {
    std::vector<std::pair<std::size_t, std::size_t>> match;  // axis (or replicate) -> value index
    std::string pointer;
    json set;  // overrides only
    long used = 0;
  };
  std::vector<Condition> exclusions_, overrides_;
  std::map<std::string, std::string> table_sha_;  // table file -> SHA-256 of its bytes

  // The equilibrium-surface table a run reads (model.table_path, else the shipped one of its
  // dihedral angle) is part of its identity by content: an edited table is a different run.
  const std::string& table_sha256(const SimulationParams& p, const std::string& run_where) {
    std::string path = p.model.table_path;
    if (path.empty()) {
      try {
        path = shipped_table_path(p.material.dihedral_psi_deg);
      } catch (const InputError& e) {
        throw JsonError(run_where, "/material/dihedral_psi_deg (resolved parameters)", e.what());
      }
    }
    auto it = table_sha_.find(path);
    if (it != table_sha_.end()) return it->second;
    std::string bytes;
    try {
      bytes = read_file_bytes(path, kMaxJsonFileBytes, "equilibrium-surface table");
    } catch (const InputError& e) {
      throw JsonError(run_where, "/model/table_path (resolved parameters)",
                      "cannot read the equilibrium-surface table " + path + " (" + e.what() + ")");
    }
    return table_sha_[path] = sha256_hex(bytes);
  }

  std::size_t replicate_axis() const { return axes_.size(); }  // pseudo-axis index

  void read_top_level() {
    const json doc(doc_);
    ObjectReader r(doc, where_, "");
    std::string name, description;
    r.string("name", name);
    r.string("description", description);
    long seed = 1;
    r.integer("seed", seed, 0, (1L << 53) - 1);
    seed_ = static_cast<std::uint64_t>(seed);
    r.integer("replicates", replicates_, 1, 1000);
    for (const char* k : {"setups", "packing", "axes", "zip", "exclude", "overrides"}) r.raw(k);
    if (const json* b = r.raw("base")) {
      SimulationParams scratch;  // each piece is checked where it is written
      detail::read_simulation_params(*b, where_, "/base", scratch);
      base_ = *b;
    }
    r.finish();
    if (const json* p = doc.contains("packing") ? &doc["packing"] : nullptr) {
      ObjectReader pr(*p, where_, "/packing");
      json mirror = json::object();
      for (const auto& k : detail::packing_common_keys())
        if (const json* v = pr.raw(k.c_str())) mirror[k] = *v;
      pr.finish();
      packing_common_ = reread_packing(mirror, "/packing");
    }
  }

  // Runs a partial PackingParams object through the struct reader, with errors placed at `at`.
  PackingParams reread_packing(const json& mirror, const std::string& at, PackingParams p = {}) {
    json full = to_json(p);
    merge_into(full, mirror);
    try {
      return packing_params_from_json(full, where_);
    } catch (const JsonError& e) {
      relocate(e, "", at);
    }
  }

  // A setup {"file": ..., "sha256": ...}: the file is read and checked now, so that a plan never
  // names a packing that cannot be had; its density and size stand in for generator parameters.
  void read_file_setup(const std::string& name, const json& v, const std::string& at) {
    ObjectReader r(v, where_, at);
    std::string file, sha;
    r.string("file", file);
    const bool has_sha = r.string("sha256", sha);
    r.finish();
    std::filesystem::path path(file);
    if (path.is_relative()) path = base_dir_ / path;
    path = std::filesystem::absolute(path).lexically_normal();
    Configuration c;
    try {
      if (!has_sha) {
        const std::string digest =
            sha256_hex(read_file_bytes(path.string(), kMaxPackingFileBytes, "packing file"));
        fail(where_, at,
             "\"sha256\" with the file's digest, which pins the packing to the study (" + path.string() +
                 " has \"" + digest + "\")",
             "a packing file without it");
      }
      c = read_planned_packing(path.string(), sha);
    } catch (const JsonError&) {
      throw;
    } catch (const InputError& e) {
      throw JsonError(where_, r.pointer("file"), e.what());
    }
    PackingParams p;  // what the plan checks against: the file's density and size
    p.n_particles = static_cast<long>(c.size());
    p.density = c.density();
    setups_.emplace_back(name, p);
    file_setups_[name] = FileSetup{path.string(), sha};
  }

  void read_setups() {
    const ojson& setups = doc_.at("setups");
    for (const auto& [name, value] : setups.items()) {
      const std::string at = pointer_append("/setups", name);
      const json v(value);
      if (v.contains("file")) {
        read_file_setup(name, v, at);
        continue;
      }
      for (const char* k : {"n_particles", "density"})
        if (!v.contains(k))
          fail(where_, at,
               std::string("the required key \"") + k +
                   "\" (or \"file\" and \"sha256\" for a setup read from a packing file)",
               "an object without it");
      ObjectReader r(v, where_, at);
      json mirror = json::object();
      for (const char* k : {"n_particles", "distribution", "density", "sigma_ln", "truncation_sigma"})
        if (const json* x = r.raw(k)) mirror[k] = *x;
      double radius_nm = 0;
      if (r.number("median_radius_nm", radius_nm, detail::kPositive))
        mirror["median_radius_m"] = radius_nm / 1e9;  // exact decimal: 75 -> 7.5e-08
      r.finish();
      PackingParams p = reread_packing(mirror, at, packing_common_);
      if (p.distribution == SizeDistribution::mono)
        for (const char* k : {"sigma_ln", "truncation_sigma"})
          if (v.contains(k))
            fail(where_, pointer_append(at, k),
                 "no " + std::string(k) + " for a mono-sized setup (it applies to \"lognormal\")",
                 v[k]);
      setups_.emplace_back(name, p);
    }
  }

  std::size_t axis_index(const std::string& name) const {
    for (std::size_t i = 0; i < axes_.size(); ++i)
      if (axes_[i].name == name) return i;
    return axes_.size();
  }

  std::string axis_list() const {
    std::string s;
    for (const auto& a : axes_) s += (s.empty() ? "" : ", ") + a.name;
    if (replicates_ > 1) s += ", replicate";
    return s;
  }

  void read_axes() {
    static const json defaults = every_parameter_key();
    const ojson& axes = doc_.at("axes");
    if (!axes.contains("setup")) {  // all setups, in file order
      Axis a{"setup", AxisKind::setup, {}, json::array(), "/setups"};
      for (const auto& [name, p] : setups_) a.values.push_back(name);
      axes_.push_back(a);
    }
    for (const auto& [name, values] : axes.items()) {
      Axis a{name, AxisKind::run, {}, json(values), pointer_append("/axes", name)};
      if (!a.values.is_array() || a.values.empty())
        fail(where_, a.pointer, "a non-empty array of values", a.values);
      if (name == "setup") a.kind = AxisKind::setup;
      else if (name == "z0") a.kind = AxisKind::z0;
      else if (name == "variant") a.path = {"model", "variant"};
      else if (name == "replicate")
        fail(where_, a.pointer, "no \"replicate\" axis (set \"replicates\": N instead)",
             a.values);
      else a.path = split_path(name);
      if (a.kind == AxisKind::run) {
        check_run_axis_path(a, defaults);
        for (const auto& other : axes_)  // one parameter, one axis ("variant" is model.variant)
          if (other.kind == AxisKind::run &&
              std::equal(other.path.begin(),
                         other.path.begin() + std::min(other.path.size(), a.path.size()),
                         a.path.begin()))
            fail(where_, a.pointer,
                 "an axis of its own parameter, not one that axis \"" + other.name + "\" sets",
                 "\"" + name + "\"");
      }
      for (std::size_t i = 0; i < a.values.size(); ++i) {
        const std::string vp = pointer_append(a.pointer, i);
        if (find_value(a.values, a.values[i]) != i)
          fail(where_, vp, "each value once in an axis", a.values[i]);
        check_axis_value(a, a.values[i], vp);
      }
      axes_.push_back(a);
    }
  }

  void check_run_axis_path(const Axis& a, const json& defaults) const {
    if (a.path == std::vector<std::string>{"threads"})
      fail(where_, a.pointer,
           "an axis that changes what a run computes (\"threads\" is an execution setting and "
           "not part of a run's identity)",
           "\"threads\"");
    const json* node = &defaults;
    for (const auto& tok : a.path) {
      if (!node->is_object() || !node->contains(tok))
        fail(where_, a.pointer,
             "an axis \"setup\", \"z0\", \"variant\" or a run parameter path such as "
             "\"quasi_static.max_step_strain\"",
             "\"" + a.name + "\" (no parameter \"" + tok + "\" there)");
      node = &(*node)[tok];
    }
  }

  void check_axis_value(const Axis& a, const json& v, const std::string& vp) const {
    switch (a.kind) {
      case AxisKind::setup: {
        std::string names;
        for (const auto& [n, p] : setups_) names += (names.empty() ? "" : ", ") + ("\"" + n + "\"");
        const bool known = v.is_string() && std::any_of(setups_.begin(), setups_.end(),
                                                        [&](const auto& s) { return s.first == v.get<std::string>(); });
        if (!known) fail(where_, vp, "the name of a setup (" + names + ")", v);
        break;
      }
      case AxisKind::z0:
        if (!v.is_number() || !(v.get<double>() >= 1 && v.get<double>() <= 12))
          fail(where_, vp, "a coordination number Z0 in [1, 12]", v);
        break;
      case AxisKind::run: {
        SimulationParams scratch;
        const std::string inner = path_pointer(a.path);
        try {
          detail::read_simulation_params(nest(a.path, v), where_, "", scratch);
        } catch (const JsonError& e) {
          relocate(e, inner, vp);
        }
        break;
      }
    }
  }

  void read_zip() {
    if (!doc_.contains("zip")) return;
    const json zip(doc_.at("zip"));
    std::vector<int> group_of(axes_.size(), -1);
    std::vector<std::vector<std::size_t>> groups;
    for (std::size_t g = 0; g < zip.size(); ++g) {
      const std::string gp = pointer_append("/zip", g);
      std::vector<std::size_t> members;
      for (std::size_t k = 0; k < zip[g].size(); ++k) {
        const std::string name = zip[g][k].get<std::string>();
        const std::size_t i = axis_index(name);
        if (i == axes_.size())
          fail(where_, pointer_append(gp, k), "the name of an axis (" + axis_list() + ")",
               zip[g][k]);
        if (group_of[i] >= 0)
          fail(where_, pointer_append(gp, k), "each axis in at most one zip group", zip[g][k]);
        group_of[i] = static_cast<int>(g);
        members.push_back(i);
      }
      for (std::size_t i : members)
        if (axes_[i].values.size() != axes_[members[0]].values.size())
          fail(where_, gp,
               "axes of one length in a zip group (" + axes_[members[0]].name + " has " +
                   std::to_string(axes_[members[0]].values.size()) + " values)",
               "\"" + axes_[i].name + "\" with " + std::to_string(axes_[i].values.size()));
      groups.push_back(members);
    }
    // A zip group varies at the place of its first axis; other axes are factors of their own.
    std::vector<bool> placed(groups.size(), false);
    factors_.clear();
    for (std::size_t i = 0; i < axes_.size(); ++i) {
      if (group_of[i] < 0) factors_.push_back({i});
      else if (!placed[group_of[i]]) {
        placed[group_of[i]] = true;
        factors_.push_back(groups[group_of[i]]);
      }
    }
  }

  // {"axis": value, ...} -> axis/value indices; unknown axes and values are errors.
  Condition read_condition(const json& c, const std::string& at) const {
    Condition out;
    out.pointer = at;
    if (!c.is_object() || c.empty()) fail(where_, at, "an object {\"axis\": value, ...}", c);
    for (const auto& [name, v] : c.items()) {
      const std::string vp = pointer_append(at, name);
      if (name == "replicate" && replicates_ > 1) {
        if (!v.is_number() || v.get<double>() < 0 || v.get<double>() >= double(replicates_) ||
            v.get<double>() != double(long(v.get<double>())))
          fail(where_, vp, "a replicate index in [0, " + std::to_string(replicates_ - 1) + "]", v);
        out.match.emplace_back(replicate_axis(), std::size_t(v.get<double>()));
        continue;
      }
      const std::size_t i = axis_index(name);
      if (i == axes_.size())
        fail(where_, vp, "the name of an axis (" + axis_list() + ")", "\"" + name + "\"");
      const std::size_t k = find_value(axes_[i].values, v);
      if (k == axes_[i].values.size())
        fail(where_, vp,
             "one of the values of axis " + name + " (" + values_text(axes_[i].values) + ")", v);
      out.match.emplace_back(i, k);
    }
    return out;
  }

  void read_exclusions() {
    if (!doc_.contains("exclude")) return;
    const json ex(doc_.at("exclude"));
    for (std::size_t k = 0; k < ex.size(); ++k)
      exclusions_.push_back(read_condition(ex[k], pointer_append("/exclude", k)));
  }

  void read_overrides() {
    if (!doc_.contains("overrides")) return;
    const json ov(doc_.at("overrides"));
    for (std::size_t k = 0; k < ov.size(); ++k) {
      const std::string at = pointer_append("/overrides", k);
      ObjectReader r(ov[k], where_, at);
      const json* when = r.raw("when");
      const json* set = r.raw("set");
      r.finish();
      if (!when) fail(where_, at, "an object with \"when\" and \"set\"", ov[k]);
      if (!set) fail(where_, at, "an object with \"when\" and \"set\"", ov[k]);
      Condition c = read_condition(*when, pointer_append(at, "when"));
      SimulationParams scratch;
      detail::read_simulation_params(*set, where_, pointer_append(at, "set"), scratch);
      c.set = *set;
      overrides_.push_back(c);
    }
  }

  static bool matches(const Condition& c, const std::vector<std::size_t>& choice) {
    return std::all_of(c.match.begin(), c.match.end(),
                       [&](const auto& m) { return choice[m.first] == m.second; });
  }

  void expand(Study& s) {
    for (const auto& a : axes_) s.axis_names.push_back(a.name);
    if (replicates_ > 1) s.axis_names.push_back("replicate");
    if (factors_.empty())
      for (std::size_t i = 0; i < axes_.size(); ++i) factors_.push_back({i});
    // Refuse before expanding: 10 axes of 100 values would be 1e20 runs and exhaust memory.
    constexpr double kMaxCombinations = 100000;
    double combinations = double(replicates_);
    for (const auto& f : factors_) combinations *= double(axes_[f[0]].values.size());
    if (combinations > kMaxCombinations)
      fail(where_, "/axes", "at most 100000 combinations of axis values and replicates",
           detail::number_text(combinations));
    // Odometer over the factors (first factor outermost), replicate innermost.
    std::vector<std::size_t> digit(factors_.size(), 0);
    std::map<std::string, std::size_t> packing_index, run_index;
    for (bool more = true; more;) {
      for (long rep = 0; rep < replicates_; ++rep) {
        std::vector<std::size_t> choice(axes_.size() + 1, 0);
        for (std::size_t f = 0; f < factors_.size(); ++f)
          for (std::size_t i : factors_[f]) choice[i] = digit[f];
        choice[replicate_axis()] = std::size_t(rep);
        add_run(s, choice, packing_index, run_index);
      }
      more = false;
      for (std::size_t f = factors_.size(); f-- > 0;) {
        if (++digit[f] < axes_[factors_[f][0]].values.size()) {
          more = true;
          break;
        }
        digit[f] = 0;
      }
    }
    for (const auto& e : exclusions_)
      if (e.used == 0)
        fail(where_, e.pointer, "an exclusion that matches some run (check zip groups)",
             "one that matches none");
    for (const auto& o : overrides_)
      if (o.used == 0)
        fail(where_, pointer_append(o.pointer, "when"), "a condition that matches some run",
             "one that matches none");
    if (s.runs.empty())
      fail(where_, "/exclude", "a study with at least one run",
           "every combination excluded");
  }

  void add_run(Study& s, const std::vector<std::size_t>& choice,
               std::map<std::string, std::size_t>& packing_index,
               std::map<std::string, std::size_t>& run_index) {
    bool excluded = false;
    for (auto& e : exclusions_)
      if (matches(e, choice)) {
        ++e.used;
        excluded = true;
      }
    if (excluded) return;

    json axes = json::object();
    std::string setup_name;
    double z0 = 0;
    bool later_z0 = false;
    json merged = base_;
    for (std::size_t i = 0; i < axes_.size(); ++i) {
      const json& v = axes_[i].values[choice[i]];
      axes[axes_[i].name] = v;
      if (axes_[i].kind == AxisKind::setup) setup_name = v.get<std::string>();
      else if (axes_[i].kind == AxisKind::z0) z0 = v.get<double>(), later_z0 = choice[i] > 0;
      else merge_into(merged, nest(axes_[i].path, v));
    }

    const long rep = long(choice[replicate_axis()]);
    // A packing file has its own Z0 and no seed: its runs are crossed with neither the z0 axis
    // nor replicates (one per combination of the other axes, recorded without z0).
    const auto file_setup = file_setups_.find(setup_name);
    const bool from_file = file_setup != file_setups_.end();
    if (from_file && (later_z0 || rep > 0)) return;
    if (from_file) axes.erase("z0");
    if (replicates_ > 1 && !from_file) axes["replicate"] = rep;
    for (auto& o : overrides_)
      if (matches(o, choice)) {
        ++o.used;
        merge_into(merged, o.set);
      }
    const std::string run_where = where_ + ": run " + axes.dump();

    SimulationParams p;
    try {
      detail::read_simulation_params(merged, run_where, "", p);
      detail::check_simulation_params(p, run_where, "");
    } catch (const JsonError& e) {
      throw JsonError(e.where, e.pointer + " (resolved parameters)", e.detail);
    }

    PackingParams pp = std::find_if(setups_.begin(), setups_.end(), [&](const auto& x) {
                         return x.first == setup_name;
                       })->second;
    if (!from_file) {
      pp.target_z = z0;
      pp.seed = derive_seed(seed_, setup_name, z0, rep);
    }
    if (p.stop.density > 0 && p.stop.density <= pp.density)
      fail(run_where, "/stop/density (resolved parameters)",
           "a stop density above the green density " + detail::number_text(pp.density) +
               " of setup " + setup_name,
           json(p.stop.density));

    RunSpec run;
    run.ordinal = static_cast<long>(s.runs.size());
    run.study = s.name;
    run.axes = axes;
    run.params = to_json(p);
    if (from_file) {
      run.packing.params = {{"file", file_setup->second.path},
                            {"sha256", file_setup->second.sha256},
                            {"n_particles", pp.n_particles}};
      run.packing.id = file_packing_identity(file_setup->second.sha256);
    } else {
      run.packing.params = to_json(pp);
      run.packing.id = packing_identity(run.packing.params);
    }
    run.id = run_identity(run.params, run.packing.id, table_sha256(p, run_where));
    if (auto it = run_index.find(run.id); it != run_index.end())
      fail(where_, "/axes",
           "runs with distinct parameters (check overrides that undo an axis)",
           "runs " + s.runs[it->second].axes.dump() + " and " + axes.dump() +
               " resolving to the same run " + short_id(run.id));
    run_index[run.id] = s.runs.size();
    if (packing_index.emplace(run.packing.id, s.packings.size()).second)
      s.packings.push_back(run.packing);
    s.runs.push_back(std::move(run));
  }
};

Study load(const std::string& text, const std::string& where, const std::string& path) {
  const ojson doc = detail::parse_json_text(text, where);
  detail::validate_against_schema(json(doc), "study.schema.json", where);
  const std::filesystem::path base =
      path.empty() ? std::filesystem::current_path() : std::filesystem::absolute(path).parent_path();
  Study s = StudyBuilder(doc, where, base).build();
  s.path = path;
  s.file_sha256 = sha256_hex(text);
  return s;
}

}  // namespace

Study load_study_text(const std::string& text, const std::string& where) {
  return load(text, where, "");
}

namespace {
std::string read_json_file(const std::string& path) {
  return read_file_bytes(path, kMaxJsonFileBytes, "JSON file");
}
}  // namespace

Study load_study(const std::string& path) { return load(read_json_file(path), path, path); }

Configuration read_planned_packing(const std::string& path, const std::string& sha256) {
  const std::string bytes = read_file_bytes(path, kMaxPackingFileBytes, "packing file");
  const std::string digest = sha256_hex(bytes);
  if (digest != sha256)
    throw InputError(path + ": the packing file changed since the study was planned (its SHA-256 is now " +
                     digest + ", the study names " + sha256 + ")");
  return parse_configuration(bytes, path);
}

nlohmann::json parse_json_file(const std::string& path) {
  return nlohmann::json(detail::parse_json_text(read_json_file(path), path));
}

}  // namespace sinter::campaign
