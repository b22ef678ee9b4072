// `study observe FILE`: every registered observable of one configuration — a segwave snapshot
// or checkpoint, or a LAMMPS data or dump file — with exactly the definitions a run records
// (docs/observables.md, "study observe"). `study observe --list`: the registry itself.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <variant>

#include "checkpoint.h"
#include "cli_util.h"
#include "format.h"
#include "lammps_data.h"
#include "observations.h"
#include "param_table.h"
#include "simulation.h"
#include "snapshot.h"
#include "worker.h"

namespace po = boost::program_options;
namespace fs = std::filesystem;

namespace segwave {

namespace {

const char* shape_name(ObservableShape s) { return s == ObservableShape::per_sample ? "per sample" : "per slice"; }

// The registry as a table, or as the Markdown table of docs/observables.md.
std::string registry_listing(const std::string& format) {
  if (format == "markdown") {
    const auto or_dash = [](std::string_view v) { return v.empty() ? std::string("–") : std::string(v); };
    const auto code = [](std::string_view v) { return v.empty() ? std::string("–") : "`" + std::string(v) + "`"; };
    std::string out = "| name | shape | unit | summary | front query | meaning |\n|---|---|---|---|---|---|\n";
    for (const ObservableSpec& o : kObservables)
      out += "| " + code(o.name) + " | " + shape_name(o.shape) + " | " + or_dash(o.unit) + " | " + code(o.plateau) +
             " | " + code(o.front_column) + " | " + std::string(o.doc) + " |\n";
    return out;
  }
  db::Table t{{"name", "shape", "unit", "summary", "front_query", "meaning"}, {}};
  for (const ObservableSpec& o : kObservables)
    t.rows.push_back({std::string(o.name), std::string(shape_name(o.shape)), std::string(o.unit),
                      std::string(o.plateau), std::string(o.front_column), std::string(o.doc)});
  return db::format_rows(t, format);
}

enum class InputKind { checkpoint, snapshot, lammps_data, lammps_dump };

const char* kind_name(InputKind k) {
  switch (k) {
    case InputKind::checkpoint: return "checkpoint";
    case InputKind::snapshot: return "snapshot";
    case InputKind::lammps_data: return "lammps-data";
    case InputKind::lammps_dump: return "lammps-dump";
  }
  return "?";
}

// HDF5 files by their signature; text files by their first item.
InputKind detect(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::invalid_argument(file.string() + ": cannot open the file");
  char head[8] = {};
  in.read(head, 8);
  if (in.gcount() == 8 && std::string(head, 8) == std::string("\x89HDF\r\n\x1a\n", 8))
    return file.filename().string().rfind("snapshot-", 0) == 0 ? InputKind::snapshot : InputKind::checkpoint;
  in.clear();
  in.seekg(0);
  std::string line;
  while (std::getline(in, line)) {
    const auto a = line.find_first_not_of(" \t\r");
    if (a == std::string::npos) continue;
    return line.compare(a, 11, "ITEM: TIMES") == 0 ? InputKind::lammps_dump : InputKind::lammps_data;
  }
  throw std::invalid_argument(file.string() + ": empty file");
}

// Options given on the command line override the file's analysis settings.
struct Overrides {
  po::variables_map vm;
  double drum_radius = 0, drum_length = 0, slice_width = 0, front_margin = 0, front_min_excess = 0,
         front_threshold = 0, penetration_fraction = 0, small_diameter = 0.002, large_diameter = 0.003,
         small_density = 1300, large_density = 1300;
  int rings = 0, min_species_count = 0, shuffles = 0;
  uint64_t seed = 1;
  int64_t step = 0, timestep = 0;
  std::string species_by, small_types;
  bool given(const char* key) const { return vm.count(key) && !vm[key].defaulted(); }
};

void apply_analysis(const Overrides& o, SimulationParams& p) {
  // Each option sets its run parameter and is checked against the parameter table's range (the
  // drum first: the slice width is bounded by its length).
  struct Option {
    const char* name;
    const char* key;  // canonical parameter key (engine/param_table.cpp)
    std::variant<const double*, const int*> value;
  };
  const Option options[] = {
      {"drum-radius", "drum.radius", &o.drum_radius},
      {"drum-length", "drum.length", &o.drum_length},
      {"slice-width", "observe.segregation.slice_width", &o.slice_width},
      {"rings", "observe.segregation.rings", &o.rings},
      {"min-species-count", "observe.segregation.min_species_count", &o.min_species_count},
      {"shuffles", "observe.segregation.shuffles", &o.shuffles},
      {"front-margin", "observe.front.margin", &o.front_margin},
      {"front-min-excess", "observe.front.min_excess", &o.front_min_excess},
      {"front-threshold", "observe.front.threshold", &o.front_threshold},
      {"penetration-fraction", "observe.front.penetration_fraction", &o.penetration_fraction},
  };
  for (const Option& opt : options) {
    if (!o.given(opt.name)) continue;
    const ParamSpec* spec = find_param(opt.key);
    if (!spec) throw std::logic_error(std::string("observe: no parameter ") + opt.key);
    const std::string shown = std::visit(
        [](auto* v) {
          if constexpr (std::is_same_v<decltype(v), const double*>) {
            return format_double(*v);
          } else {
            return std::to_string(*v);
          }
        },
        opt.value);
    try {
      std::visit(
          [&](auto* v) {
            if constexpr (std::is_same_v<decltype(v), const double*>) {
              set_param(*spec, p, ParamValue{*v});
            } else {
              set_param(*spec, p, ParamValue{static_cast<int64_t>(*v)});
            }
          },
          opt.value);
      check_param(*spec, p);
    } catch (const ParamError& e) {
      throw UsageError("--" + std::string(opt.name) + " = " + e.value() + ": " + e.allowed());
    } catch (const std::invalid_argument& e) {
      throw UsageError("--" + std::string(opt.name) + " = " + shown + ": " + e.what());
    }
  }
  if (o.given("seed")) p.scene.seed = o.seed;
}

struct Configuration {
  SimulationState state;
  InputKind kind;
  std::vector<std::string> notes;  // what could not be measured and why
  bool uniform_species = true;     // one density per species: the kinetic energy is defined
};

// The run's params.txt next to a snapshot directory, if it belongs to this snapshot's run.
std::optional<SimulationParams> run_params_of_snapshot(const fs::path& file, const std::string& hash) {
  const fs::path candidate = file.parent_path().parent_path() / kParamsFile;
  std::ifstream in(candidate);
  if (!in) return std::nullopt;
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    SimulationParams p = params_from_canonical_text(ss.str());
    if (params_hash(p) == hash) return p;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

Configuration from_snapshot(const fs::path& file) {
  const Snapshot snap = read_snapshot(file);
  Configuration c{SimulationState{}, InputKind::snapshot, {}, true};
  SimulationState& s = c.state;
  if (auto run = run_params_of_snapshot(file, snap.params_hash)) {
    s.params = *run;
    c.notes.push_back("analysis settings and seed from the run's " + std::string(kParamsFile));
  } else {
    s.params.drum = snap.drum;
    for (int k = 0; k < kNumSpecies; ++k) s.params.scene.species[k] = {snap.species_diameter[k], snap.species_density[k]};
  }
  s.step = snap.step;
  s.time = snap.time;
  s.drum_angle = snap.drum_angle;
  s.id = snap.id;
  s.species = snap.species;
  s.radius = snap.radius;
  s.position = snap.position;
  s.velocity = snap.velocity;
  c.notes.push_back("kinetic_energy: NaN, a snapshot holds no angular velocities");
  return c;
}

Configuration from_lammps(const fs::path& file, InputKind kind, const Overrides& o) {
  if (!o.given("drum-radius") || !o.given("drum-length"))
    throw UsageError(file.string() + ": a LAMMPS file does not say where the drum is: give --drum-radius and "
                     "--drum-length [m] (axis along z, caps at z = -length/2 and +length/2)");
  const LammpsAtoms a = kind == InputKind::lammps_data
                            ? read_lammps_data_atoms(file.string())
                            : read_lammps_dump(file.string(), o.given("timestep") ? std::optional<int64_t>(o.timestep)
                                                                                  : std::nullopt);
  const std::size_t n = a.id.size();
  if (n == 0) throw std::invalid_argument(file.string() + ": no atoms");
  Configuration c{SimulationState{}, kind, {}, true};
  SimulationState& s = c.state;
  // Species: by radius (two distinct radii, the smaller small), or by type (--small-types).
  std::string by = o.species_by;
  if (by.empty()) by = a.radius.empty() ? "type" : "radius";
  if (by != "radius" && by != "type") throw UsageError("--species-by = " + by + ": allowed: radius, type");
  std::vector<uint8_t> species(n);
  if (by == "radius") {
    if (a.radius.empty())
      throw UsageError(file.string() + ": --species-by radius, but the file has no radius or diameter column");
    std::set<double> radii(a.radius.begin(), a.radius.end());
    if (radii.size() != 2)
      throw UsageError(file.string() + ": --species-by radius needs exactly two distinct radii, found " +
                       std::to_string(radii.size()) + " (use --species-by type --small-types T,...)");
    for (std::size_t i = 0; i < n; ++i) species[i] = a.radius[i] == *radii.begin() ? kSmall : kLarge;
  } else {
    std::set<int> small_types;
    std::stringstream ss(o.small_types);
    std::string item;
    while (std::getline(ss, item, ','))
      try {
        std::size_t used = 0;
        small_types.insert(std::stoi(item, &used));
        if (used != item.size()) throw std::invalid_argument(item);
      } catch (const std::exception&) {
        throw UsageError("--small-types = " + o.small_types + ": a comma-separated list of atom types, e.g. 1 or 1,3");
      }
    if (small_types.empty()) throw UsageError(file.string() + ": --species-by type needs --small-types T,...");
    for (std::size_t i = 0; i < n; ++i) species[i] = small_types.count(a.type[i]) ? kSmall : kLarge;
  }
  s.params.drum.radius = o.drum_radius;
  s.params.drum.length = o.drum_length;
  s.step = o.given("step") ? o.step : a.timestep;
  s.time = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    s.id.push_back(static_cast<int32_t>(i));  // ascending atom id
    s.species.push_back(species[i]);
    s.radius.push_back(a.radius.empty() ? 0.5 * (species[i] == kSmall ? o.small_diameter : o.large_diameter) : a.radius[i]);
    s.position.push_back(a.position[i]);
  }
  if (a.radius.empty()) c.notes.push_back("radii from --small-diameter and --large-diameter");
  s.velocity = a.velocity;
  s.omega = a.omega;
  if (a.velocity.empty()) c.notes.push_back("kinetic_energy, flowing_layer_thickness, surface_speed: NaN, no velocities");
  else if (a.omega.empty()) c.notes.push_back("kinetic_energy: NaN, no angular velocities");
  // Species diameters and densities for the kinetic energy: one per species, or none.
  for (int k = 0; k < kNumSpecies; ++k) {
    double diameter = k == kSmall ? o.small_diameter : o.large_diameter;
    double density = k == kSmall ? o.small_density : o.large_density;
    bool first = true;
    for (std::size_t i = 0; i < n; ++i) {
      if (species[i] != k) continue;
      const double vol = 4.0 / 3.0 * std::numbers::pi * s.radius[i] * s.radius[i] * s.radius[i];
      const double rho = !a.density.empty() ? a.density[i] : !a.mass.empty() ? a.mass[i] / vol : density;
      if (first) {
        diameter = 2.0 * s.radius[i];
        density = rho;
        first = false;
      } else if (2.0 * s.radius[i] != diameter || rho != density) {
        c.uniform_species = false;
      }
    }
    s.params.scene.species[k] = {diameter, density};
  }
  if (!c.uniform_species) c.notes.push_back("kinetic_energy: NaN, a species has more than one radius or density");
  if (a.density.empty() && a.mass.empty()) c.notes.push_back("densities from --small-density and --large-density");
  // Every centre within the drum, to one own radius (a particle pressed into a wall).
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& x = s.position[i];
    const double r = s.radius[i];
    if (std::hypot(x.x(), x.y()) > o.drum_radius + r || std::abs(x.z()) > 0.5 * o.drum_length + r)
      throw UsageError(file.string() + ": atom id " + std::to_string(a.id[i]) + " at (" + format_double(x.x()) + ", " +
                       format_double(x.y()) + ", " + format_double(x.z()) + ") lies outside the drum of --drum-radius " +
                       format_double(o.drum_radius) + " and --drum-length " + format_double(o.drum_length) +
                       " (axis along z, centred on the origin)");
  }
  return c;
}

std::string json_number(double v) { return db::format_number(v); }

}  // namespace

int cmd_observe(const std::vector<std::string>& args) {
  std::string file, format = "table", input = "auto";
  bool list = false;
  Overrides o;
  po::options_description desc("observe options");
  desc.add_options()
      ("file", po::value(&file), "snapshot, checkpoint, LAMMPS data or dump file (positional)")
      ("format", po::value(&format)->default_value(format), "table | csv | json (--list: also markdown)")
      ("list", po::bool_switch(&list), "list the registered observables instead")
      ("input", po::value(&input)->default_value(input), "auto | checkpoint | snapshot | lammps-data | lammps-dump")
      ("drum-radius", po::value(&o.drum_radius), "mantle radius [m] (LAMMPS files; else from the file)")
      ("drum-length", po::value(&o.drum_length), "distance between the caps [m] (LAMMPS files)")
      ("slice-width", po::value(&o.slice_width), "axial slice width [m] (analysis.slice_width)")
      ("rings", po::value(&o.rings), "rings per slice (analysis.rings)")
      ("min-species-count", po::value(&o.min_species_count), "analysis.min_species_count")
      ("shuffles", po::value(&o.shuffles), "relabellings for the noise floor (analysis.shuffles)")
      ("front-margin", po::value(&o.front_margin), "analysis.front_margin [floor spreads]")
      ("front-min-excess", po::value(&o.front_min_excess), "analysis.front_min_excess")
      ("front-threshold", po::value(&o.front_threshold), "analysis.front_threshold (front_v1)")
      ("penetration-fraction", po::value(&o.penetration_fraction), "analysis.penetration_fraction")
      ("seed", po::value(&o.seed), "run seed of the floor's relabellings (default: the run's, else 1)")
      ("step", po::value(&o.step), "step of the floor's seed (default: the file's)")
      ("timestep", po::value(&o.timestep), "LAMMPS dump: the frame of this timestep (default: the last)")
      ("species-by", po::value(&o.species_by), "LAMMPS: radius (two radii, the smaller small) | type")
      ("small-types", po::value(&o.small_types), "LAMMPS with --species-by type: atom types that are small, e.g. 1,3")
      ("small-diameter", po::value(&o.small_diameter)->default_value(o.small_diameter), "LAMMPS without radii [m]")
      ("large-diameter", po::value(&o.large_diameter)->default_value(o.large_diameter), "LAMMPS without radii [m]")
      ("small-density", po::value(&o.small_density)->default_value(o.small_density), "LAMMPS without densities or masses [kg/m^3]")
      ("large-density", po::value(&o.large_density)->default_value(o.large_density), "LAMMPS without densities or masses [kg/m^3]");
  po::positional_options_description pos;
  pos.add("file", 1);
  if (!parse_options("observe", args, desc, o.vm, &pos)) return 0;
  if (list) {
    if (format != "table" && format != "csv" && format != "json" && format != "markdown")
      throw UsageError("--format = \"" + format + "\": allowed with --list: table, csv, json, markdown");
    std::cout << registry_listing(format);
    return 0;
  }
  if (format != "table" && format != "csv" && format != "json")
    throw UsageError("--format = \"" + format + "\": allowed: table, csv, json");
  if (file.empty()) throw UsageError("observe needs a FILE (or --list)");
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw std::invalid_argument(file + ": no such file");

  InputKind kind;
  if (input == "auto") kind = detect(file);
  else if (input == "checkpoint") kind = InputKind::checkpoint;
  else if (input == "snapshot") kind = InputKind::snapshot;
  else if (input == "lammps-data") kind = InputKind::lammps_data;
  else if (input == "lammps-dump") kind = InputKind::lammps_dump;
  else throw UsageError("--input = " + input + ": allowed: auto, checkpoint, snapshot, lammps-data, lammps-dump");

  Configuration c{SimulationState{}, kind, {}, true};
  if (kind == InputKind::checkpoint) {
    try {
      c.state = read_checkpoint(file);
    } catch (const CheckpointError& checkpoint_error) {
      if (input != "auto") throw;
      try {
        c = from_snapshot(file);  // an HDF5 file under another name
      } catch (const SnapshotError&) {
        throw std::invalid_argument(std::string(checkpoint_error.what()) + "; nor is it a snapshot");
      }
    }
  } else if (kind == InputKind::snapshot) {
    c = from_snapshot(file);
  } else {
    c = from_lammps(file, kind, o);
  }
  SimulationParams params = c.state.params;
  const bool lammps = kind == InputKind::lammps_data || kind == InputKind::lammps_dump;
  if (!lammps && (o.given("drum-radius") || o.given("drum-length")))
    c.notes.push_back("--drum-radius / --drum-length override the file's drum");
  apply_analysis(o, params);
  if (o.given("step")) c.state.step = o.step;
  validate_observe(params.observe);

  std::optional<DerivedConstants> constants;
  if (c.uniform_species && c.state.omega.size() == c.state.size()) {
    bool present[kNumSpecies] = {};
    for (const uint8_t sp : c.state.species) present[sp] = true;
    try {
      constants = derive_constants(params, present);
    } catch (const std::exception&) {
      c.notes.push_back("kinetic_energy: NaN, the species' masses are undefined");
    }
  }
  const ObservationLog log = observe_configuration(c.state, params, constants ? &*constants : nullptr);

  // Per-slice rows: z, then every per-slice observable.
  db::Table slices{{"z"}, {}};
  std::vector<std::size_t> per_slice, per_sample;
  for (std::size_t i = 0; i < kObservableCount; ++i)
    (kObservables[i].shape == ObservableShape::per_slice ? per_slice : per_sample).push_back(i);
  for (const std::size_t i : per_slice) slices.columns.emplace_back(kObservables[i].name);
  for (std::size_t k = 0; k < log.slices(); ++k) {
    std::vector<db::Cell> row = {log.slice_z[k]};
    for (const std::size_t i : per_slice) row.emplace_back(log.columns[i][k]);
    slices.rows.push_back(std::move(row));
  }
  // Slice means of the per-slice observables (over the slices where they are defined).
  std::vector<double> means;
  for (const std::size_t i : per_slice) {
    double sum = 0.0;
    int n = 0;
    for (const double v : log.columns[i])
      if (std::isfinite(v)) sum += v, ++n;
    means.push_back(n ? sum / n : std::nan(""));
  }

  if (format == "csv") {
    std::cout << db::format_rows(slices, db::OutputFormat::csv);
    return 0;
  }
  if (format == "table") {
    std::printf("%s (%s): %zu particles, step %lld, t = %s s; drum R = %s m, L = %s m\n", file.c_str(),
                kind_name(c.kind), c.state.size(), static_cast<long long>(c.state.step),
                db::format_number(c.state.time).c_str(), db::format_number(params.drum.radius).c_str(),
                db::format_number(params.drum.length).c_str());
    std::cout << "\n" << db::format_rows(slices, db::OutputFormat::table) << "\n";
    db::Table summary{{"observable", "value", "unit"}, {}};
    for (const std::size_t i : per_sample)
      summary.rows.push_back({std::string(kObservables[i].name), log.columns[i][0], std::string(kObservables[i].unit)});
    for (std::size_t k = 0; k < per_slice.size(); ++k)
      summary.rows.push_back({"slice mean of " + std::string(kObservables[per_slice[k]].name), means[k],
                              std::string(kObservables[per_slice[k]].unit)});
    std::cout << db::format_rows(summary, db::OutputFormat::table);
    for (const std::string& note : c.notes) std::cout << "note: " << note << "\n";
    return 0;
  }
  // JSON: the file, the drum, the analysis settings, the per-sample summary, the slices.
  std::string out = "{\n  \"file\": " + db::json_string(file) + ",\n  \"input\": \"" + kind_name(c.kind) +
                    "\",\n  \"particles\": " + std::to_string(c.state.size()) +
                    ",\n  \"step\": " + std::to_string(c.state.step) + ",\n  \"time\": " + json_number(c.state.time) +
                    ",\n  \"drum\": {\"radius\": " + json_number(params.drum.radius) +
                    ", \"length\": " + json_number(params.drum.length) + "},\n";
  const SegregationParams& sp = params.observe.segregation;
  const FrontParams& fp = params.observe.front;
  out += "  \"analysis\": {\"slice_width\": " + json_number(sp.slice_width) + ", \"rings\": " +
         std::to_string(sp.rings) + ", \"min_species_count\": " + std::to_string(sp.min_species_count) +
         ", \"shuffles\": " + std::to_string(sp.shuffles) + ", \"front_margin\": " + json_number(fp.margin) +
         ", \"front_min_excess\": " + json_number(fp.min_excess) + ", \"front_threshold\": " +
         json_number(fp.threshold) + ", \"penetration_fraction\": " + json_number(fp.penetration_fraction) +
         ", \"seed\": " + std::to_string(params.scene.seed) + "},\n  \"summary\": {";
  for (std::size_t k = 0; k < per_sample.size(); ++k)
    out += std::string(k ? ", " : "") + "\"" + std::string(kObservables[per_sample[k]].name) +
           "\": " + json_number(log.columns[per_sample[k]][0]);
  out += "},\n  \"slice_means\": {";
  for (std::size_t k = 0; k < per_slice.size(); ++k)
    out += std::string(k ? ", " : "") + "\"" + std::string(kObservables[per_slice[k]].name) + "\": " + json_number(means[k]);
  out += "},\n  \"notes\": [";
  for (std::size_t k = 0; k < c.notes.size(); ++k) out += (k ? ", " : "") + db::json_string(c.notes[k]);
  out += "],\n  \"slices\": ";
  std::string rows = db::format_rows(slices, db::OutputFormat::json);
  if (!rows.empty() && rows.back() == '\n') rows.pop_back();
  std::string indented;
  for (const char ch : rows) indented += ch == '\n' ? std::string("\n  ") : std::string(1, ch);
  out += indented + "\n}\n";
  std::cout << out;
  return 0;
}

}  // namespace segwave
