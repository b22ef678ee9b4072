#include "sweep.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <variant>
#include <set>
#include <sstream>

#include "number_text.h"
#include "param_table.h"
#include "scene.h"
#include "simulation.h"

namespace segwave {

namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// The schema: every key a sweep file accepts. The run parameters come from the engine's
// parameter table (engine/param_table.h) under their sweep-file names (kFileNames); the study
// and run settings that are not part of a run's parameters are listed here (kSettings).

enum class Kind { real, int32, int64, uint64, boolean, name, string, sweep, real_list };

struct KeySpec {
  std::string path;                 // dotted key in the sweep file
  const ParamSpec* param = nullptr; // the run parameter it sets; null for a study or run setting
  const char* canonical = "";       // param's canonical key; "" for a setting
  Kind kind = Kind::real;
  std::string allowed;  // what is allowed, with the unit
};

constexpr const char* kTables[] = {"study", "drum", "particles", "contact", "numerics", "run", "analysis", "sweep"};

struct SettingKey {
  const char* path;
  Kind kind;
  const char* allowed;
};
// Settings are range-checked here (read_study, read_run_settings, read_ratios, read_replicas,
// read_more_replicas).
constexpr SettingKey kSettings[] = {
    {"study.name", Kind::string, "a non-empty name without '/' (default: the sweep file's name without extension)"},
    {"study.output", Kind::string, "a directory, relative to the sweep file's directory (default: \"<name>-results\")"},
    {"study.jobs", Kind::int32, "an integer in [1, 1024]"},
    {"study.threads", Kind::int32, "an integer in [0, 1024] (0 = OpenMP default)"},
    {"run.duration", Kind::real, "a number > 0 [s]"},
    {"run.checkpoint_interval", Kind::real, "a number >= 0 [s] (0 = off)"},
    {"run.checkpoint_wall", Kind::real, "a number >= 0 [s] (0 = off)"},
    {"run.keep", Kind::int32, "an integer in [1, 1000]"},
    {"run.plateau_start", Kind::real, "a number in [0, plateau_end) [s]"},
    {"run.plateau_end", Kind::real, "a number in (plateau_start, duration] [s]"},
    {"run.snapshot_interval", Kind::real, "a number >= 0 [s] (0 = off)"},
    {"run.snapshot_times", Kind::real_list, "a list of times in [0, run.duration] [s], e.g. [1.3, 10.3, 30.5]"},
    {"run.snapshot_ratios", Kind::real_list,
     "a list of density ratios of this sweep, e.g. [0.5] (default: every run writes the snapshots)"},
    {"sweep.density_ratio", Kind::sweep,
     "a list of numbers > 0 (e.g. [0.5, 2]), { start = , stop = , step = } or { start = , stop = , count = }"},
    {"sweep.replicas", Kind::sweep, "an integer in [1, 10000]"},
    {"sweep.more_replicas", Kind::int32,
     "an integer in [1, 10000 - sweep.replicas]: replicas added at the ratios of sweep.more_replicas_at"},
    {"sweep.more_replicas_at", Kind::real_list,
     "a list of density ratios of this sweep, e.g. [0.5, 2]: the ratios that get sweep.more_replicas more"},
    {"sweep.axes", Kind::sweep,
     "a table of \"parameter\" = [values] (e.g. \"numerics.stiffness_scale\" = [0.5, 1], "
     "\"numerics.integrator\" = [\"velocity_verlet\", \"predictor_verlet\"], \"contact.rotation\" = [true, false])"},
};

// The sweep-file name of each run parameter (docs/sweep-files.md, "[sweep.axes]"): a file groups
// what a person sets together ([particles], [analysis]), so some names differ from the engine's.
// The first entry that matches wins: a whole key, or a prefix (ending in '.') replaced; a key
// that none matches keeps its name (drum.*, contact.*, numerics.*). "" = not a sweep-file key.
struct FileName {
  const char* canonical;
  const char* file;
};
constexpr FileName kFileNames[] = {
    {"scene.small.density", ""},  // sweep.density_ratio * particles.large_density
    {"numerics.threads", ""},     // [study] threads: never changes results
    {"scene.small.diameter", "particles.small_diameter"},
    {"scene.large.diameter", "particles.large_diameter"},
    {"scene.large.density", "particles.large_density"},
    {"observe.sample_interval", "run.sample_interval"},
    {"observe.front.penetration_fraction", "analysis.penetration_fraction"},
    {"scene.", "particles."},
    {"observe.segregation.", "analysis."},
    {"observe.front.", "analysis.front_"},
};
// How a message names the one parameter without a sweep-file key that the file decides.
constexpr const char* kSmallDensityName = "the small density (sweep.density_ratio * particles.large_density)";

std::string file_name_of(std::string_view canonical) {
  for (const FileName& f : kFileNames) {
    const std::string_view from = f.canonical;
    if (from.ends_with('.') ? canonical.starts_with(from) : canonical == from)
      return std::string(f.file) + (from.ends_with('.') ? std::string(canonical.substr(from.size())) : "");
  }
  return std::string(canonical);
}

Kind kind_of(const ParamSpec& p) {
  switch (param_type(p)) {
    case ParamType::real: return Kind::real;
    case ParamType::int32: return Kind::int32;
    case ParamType::int64: return Kind::int64;
    case ParamType::uint64: return Kind::uint64;
    case ParamType::boolean: return Kind::boolean;
    case ParamType::name: return Kind::name;
  }
  return Kind::real;
}

// "a number > 0 [m]", "an integer in [1, 1000]", "true or false": from the parameter's range.
std::string allowed_of(const ParamSpec& p) {
  const Kind kind = kind_of(p);
  std::string out = kind == Kind::real ? "a number " : kind == Kind::boolean || kind == Kind::name ? "" : "an integer ";
  out += param_range_text(p);
  if (*p.unit) out += std::string(" [") + p.unit + "]";
  if (p.range.note) out += std::string(" (") + p.range.note + ")";
  return out;
}

// Every key, by table (kTables' order): its settings, then its run parameters in the engine's order.
const std::vector<KeySpec>& all_keys() {
  static const std::vector<KeySpec> keys = [] {
    std::vector<KeySpec> out;
    for (const char* table : kTables) {
      const std::string prefix = std::string(table) + ".";
      for (const SettingKey& s : kSettings)
        if (std::string_view(s.path).starts_with(prefix)) out.push_back({s.path, nullptr, "", s.kind, s.allowed});
      for (const ParamSpec& p : param_table()) {
        const std::string path = file_name_of(p.key);
        if (path.starts_with(prefix)) out.push_back({path, &p, p.key, kind_of(p), allowed_of(p)});
      }
    }
    return out;
  }();
  return keys;
}

constexpr int kMaxReplicas = 10000;
constexpr std::size_t kMaxValuesPerAxis = 10000;
constexpr std::size_t kMaxRuns = 100000;
constexpr double kMaxRunSteps = 1e12;
constexpr std::size_t kMaxReportedErrors = 20;

const KeySpec* find_key(std::string_view path) {
  for (const KeySpec& k : all_keys())
    if (path == k.path) return &k;
  return nullptr;
}

const KeySpec* find_canonical(std::string_view canonical) {
  for (const KeySpec& k : all_keys())
    if (k.param && canonical == k.canonical) return &k;
  return nullptr;
}

bool is_table_name(std::string_view name) {
  return std::find(std::begin(kTables), std::end(kTables), name) != std::end(kTables);
}

std::string_view table_of(std::string_view path) { return path.substr(0, path.find('.')); }
std::string_view leaf_of(std::string_view path) {
  const std::size_t dot = path.rfind('.');
  return dot == std::string_view::npos ? path : path.substr(dot + 1);
}

// ---------------------------------------------------------------------------------------------
// Formatting.

std::string show(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest text that reads back exactly
  return std::string(buf, r.ptr);
}

// Four significant digits, for derived quantities (time steps, stability numbers).
std::string brief(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}


// Rounds to 12 significant digits, so that a range's start + k * step reads as written (0.3, not
// 0.30000000000000004) and equals the same value in a list.
double round12(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return std::strtod(buf, nullptr);
}

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::table:
      return "a table";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    default:
      return "nothing";
  }
}

std::string show(const toml::node& n) {
  if (const auto* s = n.as_string()) return "\"" + s->get() + "\"";
  if (const auto* i = n.as_integer()) return std::to_string(i->get());
  if (const auto* f = n.as_floating_point()) return show(f->get());
  if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
  std::string out;
  if (const auto* a = n.as_array()) {
    out = "[";
    for (std::size_t i = 0; i < a->size(); ++i) out += (i ? ", " : "") + show(*a->get(i));
    out += "]";
  } else if (const auto* t = n.as_table()) {
    // In the order written (a table iterates by key).
    std::vector<std::pair<toml::source_position, std::string>> entries;
    for (auto&& [k, v] : *t) entries.emplace_back(k.source().begin, std::string(k.str()) + " = " + show(v));
    std::sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    out = "{";
    for (std::size_t i = 0; i < entries.size(); ++i) out += (i ? ", " : " ") + entries[i].second;
    out += " }";
  } else {
    std::ostringstream os;
    if (const auto* d = n.as_date())
      os << *d;
    else if (const auto* tm = n.as_time())
      os << *tm;
    else if (const auto* dt = n.as_date_time())
      os << *dt;
    out = os.str();
  }
  if (out.size() > 80) out = out.substr(0, 77) + "...";
  return out;
}

// Optimal string alignment distance (Levenshtein plus adjacent transpositions).
std::size_t edit_distance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i)
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

// The candidate nearest to `path` (by the whole dotted path, or by the last part when the key
// sits in the wrong table), or "" when none is close.
std::string nearest(std::string_view path, const std::vector<std::string>& candidates) {
  const std::string_view leaf = leaf_of(path);
  std::size_t best = std::numeric_limits<std::size_t>::max();
  std::string best_name;
  for (const std::string& c : candidates) {
    std::size_t score = edit_distance(path, c);
    if (c.find('.') != std::string::npos) {
      const std::size_t other_table = table_of(c) == table_of(path) && path.find('.') != std::string_view::npos ? 0 : 1;
      score = std::min(score, edit_distance(leaf, leaf_of(c)) + other_table);
    }
    if (score < best) {
      best = score;
      best_name = c;
    }
  }
  const std::size_t tolerance = std::max<std::size_t>(2, leaf.size() / 3);
  return best <= tolerance ? best_name : "";
}

std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

// Keys people try that are spelt right but live elsewhere.
std::optional<std::string> moved_key_hint(std::string_view path) {
  static const std::map<std::string, std::string, std::less<>> hints = {
      {"particles.small_density",
       "the small particles' density is sweep.density_ratio * particles.large_density: set [sweep] density_ratio"},
      {"particles.density",
       "set particles.large_density, and the small particles' density through [sweep] density_ratio"},
      {"particles.density_ratio", "the density ratio is swept: set [sweep] density_ratio"},
      {"numerics.threads", "threads never change results: set [study] threads or pass --threads"},
      {"sweep.seed", "seeds follow from particles.seed and [sweep] replicas (replica r runs seed + r)"},
      {"sweep.seeds", "seeds follow from particles.seed and [sweep] replicas (replica r runs seed + r)"},
  };
  const auto it = hints.find(path);
  if (it == hints.end()) return std::nullopt;
  return it->second;
}

// "" when `name` is an allowed value of a name-valued parameter, else what is wrong with it.
std::string name_problem(const ParamSpec& param, const std::string& name) {
  const std::vector<std::string> names = param_names(param);
  if (std::find(names.begin(), names.end(), name) != names.end()) return "";
  if (std::string_view(param.key) == "numerics.integrator" && name == "symplectic_euler")
    return "retired: it produced velocity Verlet's trajectory under another name (the leapfrog identity, "
           "docs/physics.md)";
  return std::string("unknown ") + param_name_kind(param);
}

bool is_numeric(Kind kind) { return kind == Kind::real || kind == Kind::int32 || kind == Kind::int64; }

// An axis value as it appears in messages: 0.5, true, "predictor_verlet".
std::string show(const AxisValue& v) {
  if (const double* x = std::get_if<double>(&v)) return show(*x);
  if (const bool* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  return "\"" + std::get<std::string>(v) + "\"";
}

// ---------------------------------------------------------------------------------------------

struct Place {
  uint32_t line = 0, column = 0;  // 0 = not from a place in the file
};
Place place_of(const toml::source_region& r) { return {r.begin.line, r.begin.column}; }

// A value the file sets, and where.
struct Setting {
  const toml::node* node = nullptr;
  Place where;
};

using AxisValues = std::vector<std::pair<std::string, AxisValue>>;  // one run's axis values

struct Axis {
  std::string canonical;  // canonical parameter key
  std::string written;    // the key as written in the file
  const ParamSpec* param = nullptr;
  Kind kind = Kind::real;
  std::vector<AxisValue> values;  // sorted: numbers ascending, false before true, names alphabetically
  Place where;                    // the axis key
};

class Loader {
 public:
  explicit Loader(const fs::path& file) : file_(file), display_(file.string()) {}

  Sweep load();

 private:
  std::string at(Place p) const {
    if (p.line == 0) return display_ + ": ";
    return display_ + ":" + std::to_string(p.line) + ":" + std::to_string(p.column) + ": ";
  }
  [[noreturn]] void fail(Place p, const std::string& message) const { throw SweepError(at(p) + message); }
  // Collects an error of the file's structure (unknown key, wrong type), reported all together.
  void error(Place p, const std::string& message) { errors_.emplace_back(p, message); }
  void throw_collected() const;

  std::string read_text() const;
  void walk(const toml::table& root);
  void walk_table(const std::string& table, const toml::table& t);
  void unknown_key(Place p, const std::string& path, bool is_table);
  bool check_type(const KeySpec& spec, const toml::node& v);

  std::optional<double> number(const std::string& path) const;
  std::optional<int64_t> integer(const std::string& path) const;
  std::optional<std::string> string(const std::string& path) const;
  std::optional<std::vector<double>> numbers(const std::string& path) const;
  Place where(const std::string& path) const {
    const auto it = settings_.find(path);
    return it == settings_.end() ? Place{} : it->second.where;
  }

  std::vector<double> read_values(const std::string& path, const toml::node& n, bool integer, bool positive = false);
  std::vector<AxisValue> read_flags_or_names(const std::string& path, const toml::node& n, const KeySpec& spec);
  // The values sorted, each once: a repeat is an error at its place (both would be the same run).
  template <typename T>
  std::vector<T> sorted_once(const std::string& path, std::vector<std::pair<T, Place>> values) {
    std::stable_sort(values.begin(), values.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<T> out;
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (i > 0 && values[i].first == values[i - 1].first) {
        error(values[i].second, path + ": the value " + show(values[i].first) +
                                    " appears twice; allowed: each value once (each would be the same run)");
        continue;
      }
      out.push_back(values[i].first);
    }
    return out;
  }
  std::vector<double> read_range(const std::string& path, const toml::table& t, bool integer);
  void read_axes(const toml::table& axes, const std::string& prefix);
  void add_axis(const std::string& written, const toml::node& values, Place key_place);

  void read_study(Sweep& s) const;
  void read_run_settings(Sweep& s) const;
  std::vector<double> read_ratios();
  int read_replicas() const;
  std::vector<int> read_more_replicas(const std::vector<double>& ratios, int replicas) const;
  std::size_t ratio_index(const std::vector<double>& ratios, double x, Place p, const std::string& key) const;
  SimulationParams base_parameters() const;
  void expand(Sweep& s);
  void read_snapshot_ratios(Sweep& s, const std::vector<double>& ratios) const;
  void check_fits(const SimulationParams& p, const AxisValues& axes);
  [[noreturn]] void fail_validation(const ParamError& e, const AxisValues& axes) const;
  void check_stability(const SimulationParams& p, const AxisValues& axes) const;
  void check_grid_point(const Sweep& s, const SimulationParams& p, const AxisValues& axes) const;
  Place place_of_canonical(const std::string& canonical, bool& from_axis) const;

  fs::path file_;
  std::string display_;
  std::vector<std::pair<Place, std::string>> errors_;
  std::map<std::string, Setting> settings_;  // by sweep-file path (the Kind::sweep keys excluded)
  const toml::node* density_ratio_ = nullptr;
  Place sweep_table_;
  bool has_sweep_table_ = false;
  const toml::node* replicas_ = nullptr;
  std::vector<Axis> axes_;
  std::set<std::string> placeable_;  // scene geometries already placed once by check_fits
};

void Loader::throw_collected() const {
  if (errors_.empty()) return;
  std::vector<std::pair<Place, std::string>> sorted = errors_;
  std::stable_sort(sorted.begin(), sorted.end(), [](const auto& a, const auto& b) {
    return std::pair(a.first.line, a.first.column) < std::pair(b.first.line, b.first.column);
  });
  std::string message;
  for (std::size_t i = 0; i < sorted.size() && i < kMaxReportedErrors; ++i) {
    if (i) message += '\n';
    message += at(sorted[i].first);
    message += sorted[i].second;
  }
  if (sorted.size() > kMaxReportedErrors)
    message += "\n" + display_ + ": ... and " + std::to_string(sorted.size() - kMaxReportedErrors) + " more errors";
  throw SweepError(message);
}

std::string Loader::read_text() const {
  std::error_code ec;
  const fs::file_status st = fs::status(file_, ec);
  if (ec || !fs::exists(st)) {
    const std::string why = ec && ec != std::errc::no_such_file_or_directory ? ec.message() : "no such file";
    throw SweepError(display_ + ": cannot read the sweep file: " + why +
                     "; expected a TOML sweep file (docs/sweep-files.md)");
  }
  if (fs::is_directory(st))
    throw SweepError(display_ + ": is a directory, not a sweep file; expected a TOML sweep file (docs/sweep-files.md)");
  if (!fs::is_regular_file(st))
    throw SweepError(display_ + ": is not a regular file; expected a TOML sweep file (docs/sweep-files.md)");
  std::ifstream in(file_, std::ios::binary);
  if (!in) throw SweepError(display_ + ": cannot read the sweep file: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw SweepError(display_ + ": cannot read the sweep file: read error");
  return text.str();
}

void Loader::unknown_key(Place p, const std::string& path, bool is_table) {
  if (const auto hint = moved_key_hint(path)) {
    error(p, "unknown key " + path + ": " + *hint);
    return;
  }
  const std::string_view table = table_of(path);
  const bool top_level = path.find('.') == std::string::npos;
  std::vector<std::string> candidates;
  if (top_level && is_table) {
    for (const char* t : kTables) candidates.emplace_back(t);
    const std::string near = nearest(path, candidates);
    std::vector<std::string> tables;
    for (const char* t : kTables) tables.push_back(std::string("[") + t + "]");
    error(p, "unknown table [" + path + "]" + (near.empty() ? "" : "; did you mean [" + near + "]?") +
                 " (allowed tables: " + join(tables, ", ") + ")");
    return;
  }
  for (const KeySpec& k : all_keys()) candidates.emplace_back(k.path);
  const std::string near = nearest(path, candidates);
  std::string allowed;
  if (top_level) {
    std::vector<std::string> tables;
    for (const char* t : kTables) tables.push_back(std::string("[") + t + "]");
    allowed = "every key belongs to one of the tables " + join(tables, ", ");
  } else {
    std::vector<std::string> keys;
    for (const KeySpec& k : all_keys())
      if (table_of(k.path) == table) keys.emplace_back(leaf_of(k.path));
    allowed = "keys of [" + std::string(table) + "]: " + join(keys, ", ");
  }
  error(p, std::string(top_level ? "unknown top-level key " : "unknown key ") + path +
               (near.empty() ? "" : "; did you mean " + near + "?") + " (" + allowed + ")");
}

bool Loader::check_type(const KeySpec& spec, const toml::node& v) {
  const Place p = place_of(v.source());
  const std::string head = std::string(spec.path) + " = " + show(v) + ": ";
  const auto wrong = [&] {
    error(p, head + "wrong type (" + type_name(v) + "); allowed: " + spec.allowed);
    return false;
  };
  switch (spec.kind) {
    case Kind::real:
      if (v.is_integer()) return true;
      if (!v.is_floating_point()) return wrong();
      if (!std::isfinite(v.as_floating_point()->get())) {
        error(p, head + "not a finite number; allowed: " + spec.allowed);
        return false;
      }
      return true;
    case Kind::int32:
    case Kind::int64:
    case Kind::uint64: {
      if (!v.is_integer()) return wrong();
      const int64_t i = v.as_integer()->get();
      if ((spec.kind == Kind::int32 && (i < std::numeric_limits<int>::min() || i > std::numeric_limits<int>::max())) ||
          (spec.kind == Kind::uint64 && i < 0)) {
        error(p, head + "out of range; allowed: " + spec.allowed);
        return false;
      }
      return true;
    }
    case Kind::boolean:
      return v.is_boolean() ? true : wrong();
    case Kind::string:
      return v.is_string() ? true : wrong();
    case Kind::name:
      if (!v.is_string()) return wrong();
      if (const std::string why = name_problem(*spec.param, v.as_string()->get()); !why.empty()) {
        error(p, head + why + "; allowed: " + spec.allowed);
        return false;
      }
      return true;
    case Kind::sweep:
      return true;
    case Kind::real_list: {
      const auto* a = v.as_array();
      if (!a) return wrong();
      for (std::size_t i = 0; i < a->size(); ++i) {
        const toml::node& e = *a->get(i);
        const bool finite_float = e.is_floating_point() && std::isfinite(e.as_floating_point()->get());
        if (!e.is_integer() && !finite_float) {
          error(place_of(e.source()), std::string(spec.path) + "[" + std::to_string(i) + "] = " + show(e) +
                                          ": not a finite number; allowed: " + spec.allowed);
          return false;
        }
      }
      return true;
    }
  }
  return true;
}

void Loader::walk_table(const std::string& table, const toml::table& t) {
  for (auto&& [k, v] : t) {
    const std::string path = table + "." + std::string(k.str());
    const KeySpec* spec = find_key(path);
    if (!spec) {
      unknown_key(place_of(k.source()), path, false);
      continue;
    }
    if (spec->kind == Kind::sweep) {
      if (path == "sweep.density_ratio")
        density_ratio_ = &v;
      else if (path == "sweep.replicas")
        replicas_ = &v;
      else if (const auto* axes = v.as_table())
        read_axes(*axes, "");
      else
        error(place_of(v.source()),
              path + " = " + show(v) + ": wrong type (" + type_name(v) + "); allowed: " + spec->allowed);
      continue;
    }
    if (check_type(*spec, v)) settings_[path] = Setting{&v, place_of(v.source())};
  }
}

void Loader::walk(const toml::table& root) {
  for (auto&& [k, v] : root) {
    const std::string name(k.str());
    if (!is_table_name(name)) {
      unknown_key(place_of(k.source()), name, v.is_table());
      continue;
    }
    const toml::table* t = v.as_table();
    if (!t) {
      error(place_of(v.source()),
            name + " = " + show(v) + ": wrong type (" + type_name(v) + "); allowed: a table [" + name + "]");
      continue;
    }
    if (name == "sweep") {
      has_sweep_table_ = true;
      sweep_table_ = place_of(t->source());
    }
    walk_table(name, *t);
  }
}

std::optional<double> Loader::number(const std::string& path) const {
  const auto it = settings_.find(path);
  if (it == settings_.end()) return std::nullopt;
  if (const auto* i = it->second.node->as_integer()) return static_cast<double>(i->get());
  return it->second.node->as_floating_point()->get();
}
std::optional<int64_t> Loader::integer(const std::string& path) const {
  const auto it = settings_.find(path);
  if (it == settings_.end()) return std::nullopt;
  return it->second.node->as_integer()->get();
}
std::optional<std::string> Loader::string(const std::string& path) const {
  const auto it = settings_.find(path);
  if (it == settings_.end()) return std::nullopt;
  return it->second.node->as_string()->get();
}

std::optional<std::vector<double>> Loader::numbers(const std::string& path) const {
  const auto it = settings_.find(path);
  if (it == settings_.end()) return std::nullopt;
  std::vector<double> out;
  for (const toml::node& e : *it->second.node->as_array())
    out.push_back(e.is_integer() ? static_cast<double>(e.as_integer()->get()) : e.as_floating_point()->get());
  return out;
}

// A number, a list of numbers or a range table; values sorted, without duplicates.
std::vector<double> Loader::read_values(const std::string& path, const toml::node& n, bool integer, bool positive) {
  const Place p = place_of(n.source());
  const std::string kind = integer ? "integers" : "numbers";
  const std::string allowed =
      "a list of " + kind + " (e.g. [1, 2]), { start = , stop = , step = } or { start = , stop = , count = }";
  std::vector<std::pair<double, Place>> values;
  const auto element = [&](const toml::node& e, const std::string& where) {
    const Place ep = place_of(e.source());
    if (e.is_integer()) {
      values.emplace_back(static_cast<double>(e.as_integer()->get()), ep);
    } else if (e.is_floating_point() && !integer) {
      const double v = e.as_floating_point()->get();
      if (!std::isfinite(v)) {
        error(ep, path + where + " = " + show(e) + ": not a finite number; allowed: " + allowed);
        return;
      }
      values.emplace_back(v, ep);
    } else {
      error(ep, path + where + " = " + show(e) + ": wrong type (" + type_name(e) + "); allowed: " + allowed);
    }
  };
  if (const auto* a = n.as_array()) {
    if (a->empty()) {
      error(p, path + " = []: empty list; allowed: " + allowed);
      return {};
    }
    for (std::size_t i = 0; i < a->size(); ++i) element(*a->get(i), "[" + std::to_string(i) + "]");
  } else if (const auto* t = n.as_table()) {
    for (double v : read_range(path, *t, integer)) values.emplace_back(v, p);
  } else {
    element(n, "");
  }
  if (values.size() > kMaxValuesPerAxis) {
    error(p, path + ": " + std::to_string(values.size()) + " values; allowed: at most " +
                 std::to_string(kMaxValuesPerAxis));
    return {};
  }
  if (positive)
    for (const auto& [v, vp] : values)
      if (!(v > 0)) {
        error(vp, path + ": the value " + show(v) + " is out of range; allowed: numbers > 0");
        return {};
      }
  return sorted_once(path, std::move(values));
}

// { start, stop, step }: start + k * step for k = 0, 1, ... up to stop (included when it is
// reached within 1e-9 of a step). { start, stop, count }: count values, both ends included.
// Every value is rounded to 12 significant digits.
std::vector<double> Loader::read_range(const std::string& path, const toml::table& t, bool integer) {
  const Place p = place_of(t.source());
  const std::string allowed =
      "{ start = , stop = , step = } with step > 0, or { start = , stop = , count = } with count >= 1";
  std::optional<double> start, stop, step;
  std::optional<int64_t> count;
  bool ok = true;
  for (auto&& [k, v] : t) {
    const std::string name(k.str());
    const std::string full = path + "." + name;
    if (name != "start" && name != "stop" && name != "step" && name != "count") {
      const std::string near = nearest(name, {"start", "stop", "step", "count"});
      error(place_of(k.source()), "unknown key " + full +
                                      (near.empty() ? "" : "; did you mean " + path + "." + near + "?") +
                                      " (a range has the keys start, stop and step or count)");
      ok = false;
      continue;
    }
    const Place vp = place_of(v.source());
    if (name == "count") {
      if (!v.is_integer() || v.as_integer()->get() < 1 || v.as_integer()->get() > int64_t(kMaxValuesPerAxis)) {
        error(vp, full + " = " + show(v) + ": allowed: an integer in [1, " + std::to_string(kMaxValuesPerAxis) + "]");
        ok = false;
        continue;
      }
      count = v.as_integer()->get();
      continue;
    }
    double x;
    if (v.is_integer()) {
      x = static_cast<double>(v.as_integer()->get());
    } else if (v.is_floating_point() && !integer && std::isfinite(v.as_floating_point()->get())) {
      x = v.as_floating_point()->get();
    } else {
      error(vp, full + " = " + show(v) + ": wrong type (" + type_name(v) +
                    "); allowed: " + (integer ? "an integer" : "a finite number"));
      ok = false;
      continue;
    }
    (name == "start" ? start : name == "stop" ? stop : step) = x;
  }
  if (!ok) return {};
  if (!start || !stop || step.has_value() == count.has_value()) {
    error(p, path + " = " + show(t) + ": incomplete range; allowed: " + allowed);
    return {};
  }
  if (*stop < *start) {
    error(p, path + " = " + show(t) + ": stop < start; allowed: stop >= start");
    return {};
  }
  std::vector<double> out;
  if (step) {
    if (!(*step > 0)) {
      error(p, path + " = " + show(t) + ": step must be > 0");
      return {};
    }
    const double span = (*stop - *start) / *step;
    if (!(span < double(kMaxValuesPerAxis))) {
      error(p, path + " = " + show(t) + ": more than " + std::to_string(kMaxValuesPerAxis) +
                   " values; allowed: at most " + std::to_string(kMaxValuesPerAxis));
      return {};
    }
    const int64_t last = static_cast<int64_t>(std::floor(span + 1e-9));
    for (int64_t k = 0; k <= last; ++k) out.push_back(round12(*start + static_cast<double>(k) * *step));
  } else {
    if (*count == 1 && *start != *stop) {
      error(p, path + " = " + show(t) + ": count = 1 needs start = stop; allowed: count >= 2, or start = stop");
      return {};
    }
    for (int64_t k = 0; k < *count; ++k) {
      const double v = k == *count - 1
                           ? *stop
                           : *start + (*stop - *start) * static_cast<double>(k) / static_cast<double>(*count - 1);
      out.push_back(round12(v));
    }
    if (integer)
      for (double v : out)
        if (v != std::floor(v)) {
          error(p, path + " = " + show(t) + ": gives the non-integer value " + show(v) + "; allowed: integer values");
          return {};
        }
  }
  return out;
}

// [sweep.axes] entries: "numerics.stiffness_scale" = [...] (quoted), or dotted keys, which TOML
// reads as nested tables.
void Loader::read_axes(const toml::table& axes, const std::string& prefix) {
  for (auto&& [k, v] : axes) {
    const std::string name = prefix + std::string(k.str());
    const toml::table* t = v.as_table();
    const bool range =
        t && (t->contains("start") || t->contains("stop") || t->contains("step") || t->contains("count"));
    const bool known = find_key(name) || find_canonical(name);
    if (t && !range && !known)
      read_axes(*t, name + ".");
    else
      add_axis(name, v, place_of(k.source()));
  }
}

void Loader::add_axis(const std::string& written, const toml::node& values, Place key_place) {
  const std::string path = "sweep.axes.\"" + written + "\"";
  const KeySpec* spec = find_canonical(written);
  if (!spec) spec = find_key(written);
  const std::string axis_help =
      "allowed: a parameter of a run by its canonical or sweep-file key, e.g. "
      "\"numerics.stiffness_scale\", \"drum.omega\", \"numerics.integrator\" or \"contact.rotation\" "
      "(docs/sweep-files.md)";
  if (!spec) {
    std::vector<std::string> candidates;
    for (const KeySpec& k : all_keys())
      if (*k.canonical && k.kind != Kind::uint64) {
        candidates.emplace_back(k.canonical);
        candidates.emplace_back(k.path);
      }
    const std::string near = nearest(written, candidates);
    error(key_place,
          "unknown axis " + path + (near.empty() ? "" : "; did you mean \"" + near + "\"?") + "; " + axis_help);
    return;
  }
  const std::string canonical = spec->canonical;
  if (canonical == "scene.small.density" || canonical == "scene.large.density") {
    error(key_place,
          "axis " + path + ": densities are swept by sweep.density_ratio; allowed: another parameter");
    return;
  }
  if (canonical == "scene.seed") {
    error(key_place, "axis " + path +
                         ": seeds are swept by sweep.replicas (replica r runs particles.seed + r); "
                         "allowed: another parameter");
    return;
  }
  if (canonical.empty()) {
    error(key_place, "axis " + path + ": " + spec->path +
                         " is a setting shared by every run, not a parameter of one; " + axis_help);
    return;
  }
  if (canonical == "numerics.allow_unstable_dt") {
    error(key_place, "axis " + path +
                         ": the stability guard is not a model knob (an axis over it would run grid points "
                         "past their limits unannounced); allowed: another parameter, or set "
                         "numerics.allow_unstable_dt = true");
    return;
  }
  for (const Axis& a : axes_)
    if (a.canonical == canonical) {
      error(key_place,
            "axis " + path + ": the same parameter as the axis \"" + a.written + "\"; allowed: each parameter once");
      return;
    }
  Axis axis;
  axis.canonical = canonical;
  axis.written = written;
  axis.param = spec->param;
  axis.kind = spec->kind;
  axis.where = key_place;
  if (is_numeric(spec->kind)) {
    const bool integer = spec->kind != Kind::real;
    const std::vector<double> numbers = read_values(path, values, integer);
    const double limit = spec->kind == Kind::int32 ? double(std::numeric_limits<int>::max()) : 9.0e15;
    for (double v : numbers) {
      if (integer && std::abs(v) > limit) {
        error(key_place, path + ": the value " + show(v) + " is too large; allowed: " + spec->allowed);
        return;
      }
      axis.values.emplace_back(v);
    }
  } else {
    axis.values = read_flags_or_names(path, values, *spec);
  }
  if (!axis.values.empty()) axes_.push_back(std::move(axis));
}

// The values of a boolean or name-valued axis: a list (or one value) of TOML booleans, or of
// allowed names; no ranges, no duplicates; sorted (false before true, names alphabetically).
std::vector<AxisValue> Loader::read_flags_or_names(const std::string& path, const toml::node& n, const KeySpec& spec) {
  const bool flags = spec.kind == Kind::boolean;
  const std::string allowed =
      flags ? "a list of booleans, e.g. [false, true]" : std::string("a list of names, each ") + spec.allowed;
  std::vector<std::pair<AxisValue, Place>> values;
  const auto element = [&](const toml::node& e, const std::string& where) {
    const Place ep = place_of(e.source());
    const std::string head = path + where + " = " + show(e) + ": ";
    if (flags ? !e.is_boolean() : !e.is_string()) {
      error(ep, head + "wrong type (" + type_name(e) + "); allowed: " + allowed);
      return;
    }
    if (flags) {
      values.emplace_back(e.as_boolean()->get(), ep);
      return;
    }
    const std::string name = e.as_string()->get();
    if (const std::string why = name_problem(*spec.param, name); !why.empty()) {
      error(ep, head + why + "; allowed: " + allowed);
      return;
    }
    values.emplace_back(name, ep);
  };
  if (const auto* a = n.as_array()) {
    if (a->empty()) {
      error(place_of(n.source()), path + " = []: empty list; allowed: " + allowed);
      return {};
    }
    for (std::size_t i = 0; i < a->size(); ++i) element(*a->get(i), "[" + std::to_string(i) + "]");
  } else if (n.is_table()) {
    error(place_of(n.source()), path + " = " + show(n) + ": a range takes numbers; allowed: " + allowed);
    return {};
  } else {
    element(n, "");
  }
  return sorted_once(path, std::move(values));
}

void Loader::read_study(Sweep& s) const {
  const auto bad_name = [](const std::string& n) {
    if (n.empty() || n == "." || n == ".." || n.find('/') != std::string::npos || n.find('\\') != std::string::npos)
      return true;
    return std::any_of(n.begin(), n.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; });
  };
  s.name = string("study.name").value_or(file_.stem().string());
  if (bad_name(s.name)) {
    const Place p = where("study.name");
    fail(p, std::string("study.name = \"") + s.name + "\"" + (p.line ? "" : " (from the file name)") +
                ": not a usable name; allowed: " + find_key("study.name")->allowed);
  }
  const std::string output = string("study.output").value_or(s.name + "-results");
  if (output.empty())
    fail(where("study.output"),
         "study.output = \"\": empty; allowed: " + std::string(find_key("study.output")->allowed));
  fs::path out = fs::path(output);
  if (out.is_relative()) out = s.file.parent_path() / out;
  out = out.lexically_normal();
  if (!out.has_filename() && out.has_parent_path() && out != out.root_path()) out = out.parent_path();
  s.output_dir = out;
  const auto ranged = [&](const char* key, int lo, int hi, int& field) {
    if (const auto v = integer(key)) {
      if (*v < lo || *v > hi)
        fail(where(key),
             std::string(key) + " = " + std::to_string(*v) + ": out of range; allowed: " + find_key(key)->allowed);
      field = static_cast<int>(*v);
    }
  };
  ranged("study.jobs", 1, 1024, s.jobs);
  ranged("study.threads", 0, 1024, s.threads);
  ranged("run.keep", 1, 1000, s.run.keep);
}

void Loader::read_run_settings(Sweep& s) const {
  RunSettings& r = s.run;
  const auto get = [&](const char* key, double& field, bool zero_ok) {
    if (const auto v = number(key)) {
      if (zero_ok ? !(*v >= 0) : !(*v > 0))
        fail(where(key), std::string(key) + " = " + show(*v) + ": out of range; allowed: " + find_key(key)->allowed);
      field = *v;
    }
  };
  get("run.duration", r.duration, false);
  get("run.checkpoint_interval", r.checkpoint_interval, true);
  get("run.checkpoint_wall", r.checkpoint_wall, true);
  get("run.snapshot_interval", r.snapshot_interval, true);
  if (const auto times = numbers("run.snapshot_times")) {
    for (double t : *times)
      if (!(t >= 0 && t <= r.duration))
        fail(where("run.snapshot_times"), "run.snapshot_times: " + show(t) +
                                              " is out of range; allowed: times in [0, run.duration = " +
                                              show(r.duration) + "] [s]");
    r.snapshot_times = *times;
    std::sort(r.snapshot_times.begin(), r.snapshot_times.end());
    r.snapshot_times.erase(std::unique(r.snapshot_times.begin(), r.snapshot_times.end()), r.snapshot_times.end());
  }
  const auto start = number("run.plateau_start"), end = number("run.plateau_end");
  r.plateau_end = end.value_or(r.duration);
  r.plateau_start = start.value_or(r.plateau_end * (2.0 / 3.0));
  if (end && !(*end > 0 && *end <= r.duration))
    fail(where("run.plateau_end"), "run.plateau_end = " + show(*end) +
                                       ": out of range; allowed: a number in (0, run.duration = " + show(r.duration) +
                                       "] [s]");
  if (start && !(*start >= 0 && *start < r.plateau_end))
    fail(where("run.plateau_start"),
         "run.plateau_start = " + show(*start) +
             ": out of range; allowed: a number in [0, run.plateau_end = " + show(r.plateau_end) + ") [s]");
}

// Where the value of a canonical parameter comes from: an axis, the file, or the default.
Place Loader::place_of_canonical(const std::string& canonical, bool& from_axis) const {
  from_axis = false;
  for (const Axis& a : axes_)
    if (a.canonical == canonical) {
      from_axis = true;
      return a.where;
    }
  if (const KeySpec* spec = find_canonical(canonical)) return where(spec->path);
  return {};
}

std::string axes_context(const AxisValues& axes) {
  if (axes.empty()) return "";
  std::vector<std::string> parts;
  for (const auto& [k, v] : axes) parts.push_back(k + " = " + show(v));
  return " (in the runs with " + join(parts, ", ") + ")";
}

// A parameter out of its range (the engine's ParamError): named by its sweep-file key and placed
// where its value comes from (an axis, the file, or the default).
void Loader::fail_validation(const ParamError& e, const AxisValues& axes) const {
  bool from_axis = false;
  const Place p = place_of_canonical(e.key(), from_axis);
  const KeySpec* spec = find_canonical(e.key());
  const std::string name = spec ? spec->path : e.key() == "scene.small.density" ? kSmallDensityName : e.key();
  const std::string the_default = spec && !from_axis && p.line == 0 ? " (the default)" : "";
  throw SweepError(at(p) + name + " = " + e.value() + the_default + ": " + e.allowed() + axes_context(axes));
}

void Loader::check_stability(const SimulationParams& p, const AxisValues& axes) const {
  if (p.numerics.allow_unstable_dt) return;
  const bool present[kNumSpecies] = {true, true};  // the scene always holds both species
  const DerivedConstants c = derive_constants(p, present);
  for (const StabilityLimit& lim : stability_limits(c)) {
    if (lim.value < lim.limit) continue;
    Place place;
    bool from_axis = false;
    for (const char* k : {"numerics.dt", "numerics.steps_per_contact", "numerics.stiffness_scale", "contact.k_n"}) {
      place = place_of_canonical(k, from_axis);
      if (place.line) break;
    }
    const std::string dt_text = p.numerics.dt > 0
                                    ? "numerics.dt = " + brief(c.dt) + " s"
                                    : "the time step dt = t_c,min / numerics.steps_per_contact = " + brief(c.dt) + " s";
    throw SweepError(at(place) + dt_text + " violates the " + lim.name + " stability limit for " + lim.pair +
                     " (value " + brief(lim.value) + " >= " + brief(lim.limit) + "); allowed: dt < " +
                     brief(lim.max_dt) +
                     " s (lower numerics.dt, raise numerics.steps_per_contact or lower numerics.stiffness_scale), "
                     "or numerics.allow_unstable_dt = true" +
                     axes_context(axes));
  }
}

std::vector<double> Loader::read_ratios() {
  const std::string allowed = find_key("sweep.density_ratio")->allowed;
  if (!density_ratio_)
    fail(has_sweep_table_ ? sweep_table_ : Place{},
         "empty sweep: no density ratios ([sweep] density_ratio is missing); allowed: " + allowed);
  std::vector<double> ratios = read_values("sweep.density_ratio", *density_ratio_, false, true);
  throw_collected();
  if (ratios.empty()) fail(place_of(density_ratio_->source()), "empty sweep: no density ratios; allowed: " + allowed);
  return ratios;
}

int Loader::read_replicas() const {
  if (!replicas_) return 1;
  const Place p = place_of(replicas_->source());
  const std::string allowed = find_key("sweep.replicas")->allowed;
  if (!replicas_->is_integer())
    fail(p,
         "sweep.replicas = " + show(*replicas_) + ": wrong type (" + type_name(*replicas_) + "); allowed: " + allowed);
  const int64_t n = replicas_->as_integer()->get();
  if (n < 1 || n > kMaxReplicas)
    fail(p, "sweep.replicas = " + std::to_string(n) + ": out of range; allowed: " + allowed);
  return static_cast<int>(n);
}

// [sweep] more_replicas and more_replicas_at: the replica count of each ratio (ratios ascending),
// sweep.replicas where more_replicas_at does not list it. The two keys come together.
std::vector<int> Loader::read_more_replicas(const std::vector<double>& ratios, int replicas) const {
  std::vector<int> counts(ratios.size(), replicas);
  const auto at = numbers("sweep.more_replicas_at");
  const auto more = integer("sweep.more_replicas");
  if (!at && !more) return counts;
  if (!at)
    fail(where("sweep.more_replicas"), "sweep.more_replicas is set but sweep.more_replicas_at is not; allowed: both "
                                       "(the ratios that get more replicas, and how many more) or neither");
  if (!more)
    fail(where("sweep.more_replicas_at"), "sweep.more_replicas_at is set but sweep.more_replicas is not; allowed: "
                                          "both (the ratios that get more replicas, and how many more) or neither");
  if (*more < 1 || *more > kMaxReplicas - replicas)
    fail(where("sweep.more_replicas"), "sweep.more_replicas = " + std::to_string(*more) +
                                           ": out of range; allowed: an integer in [1, " +
                                           std::to_string(kMaxReplicas - replicas) + "] (10000 - sweep.replicas = " +
                                           std::to_string(replicas) + ")");
  const Place p = where("sweep.more_replicas_at");
  if (at->empty()) fail(p, "sweep.more_replicas_at = []: empty; allowed: " + find_key("sweep.more_replicas_at")->allowed);
  std::vector<bool> named(ratios.size(), false);
  for (double x : *at) {
    const std::size_t i = ratio_index(ratios, x, p, "sweep.more_replicas_at");
    if (named[i]) fail(p, "sweep.more_replicas_at: " + show(x) + " appears twice; allowed: each ratio once");
    named[i] = true;
    counts[i] = replicas + static_cast<int>(*more);
  }
  return counts;
}

// The index of the sweep's ratio (ascending) that a value listed under `key` names: equal
// within 1e-9 relative (a ratio written as 0.3 in one key and reached as 0.1 + 0.2 by a range in
// another is the same ratio); a value that names none is refused with the sweep's ratios.
std::size_t Loader::ratio_index(const std::vector<double>& ratios, double x, Place p, const std::string& key) const {
  for (std::size_t i = 0; i < ratios.size(); ++i)
    if (std::abs(ratios[i] - x) <= 1e-9 * ratios[i]) return i;
  std::string listed;
  for (double r : ratios) listed += (listed.empty() ? "" : ", ") + show(r);
  fail(p, key + ": " + show(x) + " is not a density ratio of this sweep; allowed: " + listed);
}

// A TOML value of a key that check_type accepted, as the parameter table takes it.
ParamValue param_value(const toml::node& v) {
  if (const auto* i = v.as_integer()) return i->get();
  if (const auto* f = v.as_floating_point()) return f->get();
  if (const auto* b = v.as_boolean()) return b->get();
  return v.as_string()->get();
}

// An axis value as the parameter table takes it (an integer parameter's values are integral).
ParamValue param_value(const AxisValue& v) {
  if (const double* x = std::get_if<double>(&v)) return *x;
  if (const bool* b = std::get_if<bool>(&v)) return *b;
  return std::get<std::string>(v);
}

// The defaults overridden by the file's values.
SimulationParams Loader::base_parameters() const {
  SimulationParams p;
  for (const auto& [path, setting] : settings_)
    if (const KeySpec* spec = find_key(path); spec->param) set_param(*spec->param, p, param_value(*setting.node));
  return p;
}

// Checks of one grid point (ratio and axis values) that the engine's validate() leaves out.
void Loader::check_grid_point(const Sweep& s, const SimulationParams& p, const AxisValues& axes) const {
  check_stability(p, axes);
  // A step count far beyond any run (1e12 steps of the paper scene: decades), so that counts
  // derived from it (total steps, samples, checkpoints) stay exact in an int64.
  const bool present[kNumSpecies] = {true, true};
  const double dt = derive_constants(p, present).dt;
  if (!(s.run.duration / dt <= kMaxRunSteps))
    fail(where("run.duration"), "run.duration = " + show(s.run.duration) + " s is " + brief(s.run.duration / dt) +
                                    " steps of dt = " + brief(dt) + " s; allowed: at most " + brief(kMaxRunSteps) +
                                    " steps" + axes_context(axes));
  if (const double si = p.observe.sample_interval; s.run.plateau_end - s.run.plateau_start < si) {
    const Place at = where("run.plateau_start").line ? where("run.plateau_start") : where("run.plateau_end");
    fail(at, "the q_inf window [run.plateau_start, run.plateau_end] = [" + show(s.run.plateau_start) + ", " +
                 show(s.run.plateau_end) + "] s is shorter than run.sample_interval = " + show(si) +
                 " s; allowed: plateau_end - plateau_start >= sample_interval" + axes_context(axes));
  }
}

void Loader::read_snapshot_ratios(Sweep& s, const std::vector<double>& ratios) const {
  const auto only = numbers("run.snapshot_ratios");
  if (!only) return;
  const Place p = where("run.snapshot_ratios");
  if (s.run.snapshot_times.empty() && !(s.run.snapshot_interval > 0))
    fail(p, "run.snapshot_ratios is set but no snapshots are: allowed with run.snapshot_times or "
            "run.snapshot_interval");
  for (double x : *only) ratio_index(ratios, x, p, "run.snapshot_ratios");
  s.run.snapshot_ratios = *only;
}

// Counts that cannot be placed in the drum are refused here, not found out by a failing run.
void Loader::check_fits(const SimulationParams& p, const AxisValues& axes) {
  const std::string geometry = text17(p.drum.radius) + " " + text17(p.drum.length) + " " +
                               text17(p.scene.species[kSmall].diameter) + " " +
                               text17(p.scene.species[kLarge].diameter) + " " + std::to_string(p.scene.n_total) + " " +
                               std::to_string(p.scene.n_small) + " " + std::to_string(p.scene.n_large) + " " +
                               text17(p.scene.fill_fraction) + " " + text17(p.scene.solid_fraction);
  if (!placeable_.insert(geometry).second) return;
  try {
    place_particles(p);
  } catch (const std::invalid_argument& e) {
    std::string why = e.what();
    if (why.rfind("scene: ", 0) == 0) why = why.substr(7);
    Place at;
    std::string key;
    const std::pair<const char*, std::string> blamed[] = {
        {"particles.n_small", std::to_string(p.scene.n_small)},   {"particles.n_large", std::to_string(p.scene.n_large)},
        {"particles.n_total", std::to_string(p.scene.n_total)},   {"particles.fill_fraction", show(p.scene.fill_fraction)},
        {"drum.radius", show(p.drum.radius)},                     {"drum.length", show(p.drum.length)}};
    for (const auto& [k, value] : blamed) {
      bool from_axis = false;
      at = place_of_canonical(find_key(k)->canonical, from_axis);
      if (at.line) {
        key = std::string(k) + " = " + value;
        break;
      }
    }
    throw SweepError(this->at(at) + (key.empty() ? std::string() : key + ": ") + why +
                     "; allowed: counts the drum holds (fewer particles, a larger drum, or n_total = 0 for counts "
                     "from particles.fill_fraction)" + axes_context(axes));
  }
}

void Loader::expand(Sweep& s) {
  const std::vector<double> ratios = read_ratios();
  const int replicas = read_replicas();
  const std::vector<int> replicas_of = read_more_replicas(ratios, replicas);
  read_snapshot_ratios(s, ratios);
  // An axis and a fixed value of the same parameter contradict each other.
  for (const Axis& a : axes_) {
    const KeySpec* spec = find_canonical(a.canonical);
    if (settings_.count(spec->path))
      fail(a.where, "axis sweep.axes.\"" + a.written + "\": " + spec->path + " is also set (at line " +
                        std::to_string(where(spec->path).line) + "); allowed: a fixed value or an axis, not both");
  }
  std::size_t n_runs = 0;
  for (int n : replicas_of) n_runs += static_cast<std::size_t>(n);
  for (const Axis& a : axes_) n_runs *= a.values.size();
  if (n_runs > kMaxRuns)
    fail(has_sweep_table_ ? sweep_table_ : Place{},
         "the sweep expands to " + std::to_string(n_runs) + " runs; allowed: at most " + std::to_string(kMaxRuns));
  SimulationParams base;
  try {
    base = base_parameters();
  } catch (const std::invalid_argument& e) {
    throw SweepError(display_ + ": internal error: " + e.what());
  }
  // Checked before a ratio multiplies it, so that a bad large density is named as such.
  try {
    check_param(*find_param("scene.large.density"), base);
  } catch (const ParamError& e) {
    fail_validation(e, {});
  }

  std::vector<Axis> axes = axes_;
  std::sort(axes.begin(), axes.end(), [](const Axis& a, const Axis& b) { return a.canonical < b.canonical; });
  std::set<std::string> keys;
  for (std::size_t i_ratio = 0; i_ratio < ratios.size(); ++i_ratio) {
    const double ratio = ratios[i_ratio];
    std::vector<std::size_t> index(axes.size(), 0);
    for (bool more = true; more;) {
      SimulationParams params = base;
      AxisValues axis_values;
      for (std::size_t a = 0; a < axes.size(); ++a) {
        const AxisValue& v = axes[a].values[index[a]];
        try {
          set_param(*axes[a].param, params, param_value(v));
        } catch (const std::invalid_argument& e) {
          throw SweepError(display_ + ": internal error: " + e.what());
        }
        axis_values.emplace_back(axes[a].canonical, v);
      }
      set_density_ratio(params, ratio);
      const uint64_t base_seed = params.scene.seed;  // <= 2^63 - 1 (a TOML integer): no overflow
      for (int r = 0; r < replicas_of[i_ratio]; ++r) {
        params.scene.seed = base_seed + static_cast<uint64_t>(r);
        try {
          validate(params);
        } catch (const ParamError& e) {
          fail_validation(e, axis_values);
        }
        if (r == 0) {
          check_grid_point(s, params, axis_values);
          check_fits(params, axis_values);
        }
        RunSpec run{params, params_hash(params), ratio, r, axis_values};
        if (!keys.insert(run.key).second)
          throw SweepError(display_ + ": internal error: two runs of the sweep have the same parameters");
        s.runs.push_back(std::move(run));
      }
      // Next grid point of the axes (the last axis varies fastest).
      more = false;
      for (std::size_t a = axes.size(); a-- > 0 && !more;) {
        if (++index[a] < axes[a].values.size())
          more = true;
        else
          index[a] = 0;
      }
    }
  }
}

// toml++ reports an array or inline table left open where parsing gives up, which can be the next
// table header many lines on. Where the error's line follows a "key = " line whose brackets are
// not closed by then, this names that key and line too ("" otherwise). Quotes and comments are
// skipped; a multi-line string is not followed (a rare case: the error is then told as toml++ has it).
std::string unclosed_value_before(const std::string& text, std::size_t error_line) {
  std::vector<std::string> lines;
  for (std::size_t pos = 0; pos <= text.size();) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    lines.push_back(text.substr(pos, end - pos));
    pos = end + 1;
  }
  std::size_t start = 0;  // 1-based line of the last "key =" before the error line
  std::string key;
  int depth = 0;
  for (std::size_t n = 1; n < error_line && n <= lines.size(); ++n) {
    const std::string& line = lines[n - 1];
    std::size_t i = line.find_first_not_of(" \t");
    if (depth == 0) {
      if (i == std::string::npos || line[i] == '#' || line[i] == '[') continue;
      const std::size_t eq = line.find('=', i);
      if (eq == std::string::npos) continue;
      start = n;
      key = line.substr(i, line.find_last_not_of(" \t", eq - 1) + 1 - i);
      i = eq + 1;
    }
    char quote = 0;
    for (; i < line.size(); ++i) {
      const char c = line[i];
      if (quote) {
        if (c == '\\' && quote == '"') ++i;
        else if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '#') {
        break;
      } else if (c == '[' || c == '{') {
        ++depth;
      } else if (c == ']' || c == '}') {
        depth = std::max(0, depth - 1);
      }
    }
  }
  if (depth <= 0 || start == 0) return "";
  return " (the value of " + key + ", which begins at line " + std::to_string(start) + ", is not closed)";
}

Sweep Loader::load() {
  Sweep s;
  s.text = read_text();
  s.file = fs::absolute(file_).lexically_normal();
  toml::table root;
  try {
    root = toml::parse(s.text, display_);
  } catch (const toml::parse_error& e) {
    const toml::source_position b = e.source().begin;
    throw SweepError(display_ + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) + ": not valid TOML: " +
                     std::string(e.description()) + unclosed_value_before(s.text, b.line) +
                     "; expected a TOML sweep file (docs/sweep-files.md)");
  }
  walk(root);
  throw_collected();
  read_study(s);
  read_run_settings(s);
  expand(s);
  return s;
}

}  // namespace

Sweep load_sweep(const std::filesystem::path& file) { return Loader(file).load(); }

std::vector<ParameterDocRow> parameter_doc_rows() {
  std::vector<ParameterDocRow> rows;
  const SimulationParams defaults;
  for (const KeySpec& k : all_keys()) {
    if (!k.param) continue;
    const ParamSpec& p = *k.param;
    const std::size_t dot = k.path.find('.');
    std::string default_text = param_shown(p, defaults), allowed;
    if (k.kind == Kind::name) {
      default_text = "`\"" + default_text + "\"`";
      for (const std::string& name : param_names(p))
        allowed += std::string(allowed.empty() ? "" : " or ") + "`\"" + name + "\"`";
    } else {
      allowed = (is_numeric(k.kind) || k.kind == Kind::uint64) && k.kind != Kind::real ? "integer " : "";
      allowed += param_range_text(p);
    }
    if (p.range.note) allowed += std::string(" (") + p.range.note + ")";
    std::string cells = "|";
    for (const std::string& cell : {"`" + k.path.substr(dot + 1) + "`", default_text, std::string(p.unit), allowed})
      cells += cell.empty() ? " |" : " " + cell + " |";
    rows.push_back({k.path.substr(0, dot), k.path.substr(dot + 1), cells});
  }
  return rows;
}

std::vector<std::string> sweep_file_keys() {
  std::vector<std::string> keys;
  for (const KeySpec& k : all_keys()) keys.push_back(k.path);
  return keys;
}

}  // namespace segwave
