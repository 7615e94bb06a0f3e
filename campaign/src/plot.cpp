// Figures with gnuplot (pngcairo), written atomically (temporary name, then rename).
#include "sinter/campaign/plot.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "sinter/campaign/store.hpp"
#include "sinter/campaign/worker.hpp"
#include "sinter/text.hpp"

namespace fs = std::filesystem;

namespace sinter::campaign {

namespace {

struct Curve {
  std::string run_id, label;
  int group = 0;  // same label: same colour and dash
  int color = 0, dash = 0;
  std::vector<std::array<double, 3>> points;  // t_s, density, mean_z
};

// Axes that only repeat a configuration share its colour.
bool is_replicate_axis(std::string name) {
  for (auto& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name.find("seed") != std::string::npos || name.find("replicate") != std::string::npos ||
         name == "sample" || name == "rep";
}

std::string value_text(const nlohmann::json& v) {
  return v.is_string() ? v.get<std::string>() : v.dump();
}

std::string gp_string(const std::string& s) { return backslash_quoted(s); }

std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

std::string safe_name(const std::string& s) {
  std::string r;
  for (char c : s) r += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  return r;
}

void render(const std::string& gnuplot, const std::string& script, const fs::path& png) {
  fs::path tmp_png = png.parent_path() / fmt::format(".{}.tmp{}.png", png.stem().string(), getpid());
  fs::path gp = png.parent_path() / fmt::format(".{}.tmp{}.gp", png.stem().string(), getpid());
  fs::path err = png.parent_path() / fmt::format(".{}.tmp{}.err", png.stem().string(), getpid());
  {
    std::ofstream f(gp);
    f << "set output " << gp_string(tmp_png.string()) << "\n" << script;
  }
  std::string cmd = fmt::format("{} {} 2>{}", shell_quote(gnuplot), shell_quote(gp.string()),
                                shell_quote(err.string()));
  int rc = std::system(cmd.c_str());
  std::string err_text;
  try {
    err_text = read_text_file(err.string());
  } catch (const std::exception&) {
  }
  std::error_code ec;
  fs::remove(gp, ec);
  fs::remove(err, ec);
  if (rc != 0 || !fs::exists(tmp_png) || fs::file_size(tmp_png) == 0) {
    fs::remove(tmp_png, ec);
    throw std::runtime_error(fmt::format("gnuplot failed for {} (status {}): {}", png.string(), rc, err_text));
  }
  fs::rename(tmp_png, png);
}

std::string figure(const std::string& title, const std::string& xlabel, const std::string& ylabel,
                   const std::vector<Curve>& curves, int xcol, int ycol, bool logx) {
  std::ostringstream s;
  s << "set terminal pngcairo size 1100,750 noenhanced font ',11'\n"
    << "set title " << gp_string(title) << "\n"
    << "set xlabel " << gp_string(xlabel) << "\nset ylabel " << gp_string(ylabel) << "\n"
    << "set key outside right top\nset grid\n";
  if (logx) s << "set logscale x\n";
  for (std::size_t k = 0; k < curves.size(); ++k) {
    s << "$d" << k << " << EOD\n";
    for (const auto& p : curves[k].points) {
      double x = p[static_cast<std::size_t>(xcol)], y = p[static_cast<std::size_t>(ycol)];
      if (std::isfinite(x) && std::isfinite(y) && (!logx || x > 0)) s << fmt::format("{} {}\n", x, y);
    }
    s << "EOD\n";
  }
  s << "plot ";
  std::map<int, bool> titled;
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const auto& c = curves[k];
    static const char* palette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                                    "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#000000", "#aec7e8"};
    s << (k ? ", \\\n     " : "") << "$d" << k << " using 1:2 with lines lw 1.5 lc rgb '"
      << palette[c.color % 12] << "' dt " << (c.dash % 5 + 1);
    if (!titled[c.group]) {
      s << " title " << gp_string(c.label);
      titled[c.group] = true;
    } else {
      s << " notitle";
    }
  }
  s << "\n";
  return s.str();
}

}  // namespace

std::vector<std::string> plot_campaign(const PlotOptions& o) {
  Db db = Db::open(o.db_path, OpenMode::read_only);
  std::vector<std::pair<std::string, std::vector<Curve>>> studies;
  db.read([&] {
    std::vector<std::pair<std::string, std::vector<std::string>>> names;
    auto st = db.prepare("SELECT name, axis_names FROM study ORDER BY registered_at, name");
    while (st.step()) {
      std::vector<std::string> axes;
      for (const auto& a : nlohmann::json::parse(st.text(1))) axes.push_back(a.get<std::string>());
      if (o.study.empty() || st.text(0) == o.study) names.emplace_back(st.text(0), axes);
    }
    if (names.empty())
      throw InputError(o.study.empty() ? fmt::format("{}: no study recorded", o.db_path)
                                       : fmt::format("{}: no study named '{}'", o.db_path, o.study));
    for (const auto& [study, axes] : names) {
      std::vector<Curve> curves;
      std::map<std::string, int> groups, colors, dashes;
      auto runs = db.prepare(
          "SELECT m.run_id, m.axes FROM member m JOIN task t ON t.id = m.run_id "
          "WHERE m.study = ? AND EXISTS (SELECT 1 FROM sample s WHERE s.run_id = m.run_id) "
          "ORDER BY m.ordinal");
      runs.bind(1, study);
      auto pts = db.prepare("SELECT t_s, density, mean_z FROM curves WHERE run_id = ? ORDER BY seq");
      while (runs.step()) {
        Curve c;
        c.run_id = runs.text(0);
        auto ax = nlohmann::json::parse(runs.text(1));
        // Colour by all axes but the last one shown, dash type by the last one (e.g. variant).
        std::vector<std::string> shown;
        for (const auto& a : axes)
          if (ax.contains(a) && !is_replicate_axis(a)) shown.push_back(a);
        std::string key, color_key;
        for (std::size_t k = 0; k < shown.size(); ++k) {
          std::string part = shown[k] + "=" + value_text(ax[shown[k]]);
          key += (key.empty() ? "" : ", ") + part;
          if (k + 1 < shown.size() || shown.size() == 1) color_key += part + ";";
        }
        c.label = key.empty() ? "all runs" : key;
        c.group = groups.emplace(key, static_cast<int>(groups.size())).first->second;
        c.color = colors.emplace(color_key, static_cast<int>(colors.size())).first->second;
        std::string dash_key = shown.size() > 1 ? value_text(ax[shown.back()]) : "";
        c.dash = dashes.emplace(dash_key, static_cast<int>(dashes.size())).first->second;
        pts.bind(1, c.run_id);
        while (pts.step()) c.points.push_back({pts.real(0), pts.real(1), pts.real(2)});
        pts.reset();
        curves.push_back(std::move(c));
      }
      if (!curves.empty()) studies.emplace_back(study, std::move(curves));
    }
  });
  if (studies.empty()) throw InputError(fmt::format("{}: no run has a curve yet; nothing to plot", o.db_path));
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) throw InputError(fmt::format("{}: cannot create directory ({})", o.out_dir, ec.message()));
  std::vector<std::string> written;
  for (const auto& [study, curves] : studies) {
    fs::path a = fs::path(o.out_dir) / fmt::format("{}_density_vs_time.png", safe_name(study));
    render(o.gnuplot, figure(study + ": relative density vs time", "time t (s)", "relative density",
                             curves, 0, 1, false), a);
    written.push_back(a.string());
    fs::path b = fs::path(o.out_dir) / fmt::format("{}_mean_z_vs_density.png", safe_name(study));
    render(o.gnuplot, figure(study + ": mean coordination vs density", "relative density",
                             "mean coordination number Z", curves, 1, 2, false), b);
    written.push_back(b.string());
  }
  return written;
}

}  // namespace sinter::campaign
