// Sweep files (TOML): parsing, strict validation and expansion into runs. The layout and every
// key are documented in docs/sweep-files.md. Only this header's .cpp includes toml++.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "job.h"
#include "params.h"

namespace segwave {

// How long and how a run is driven (job.h's JobSettings: the worker's options), plus how q_inf
// is averaged and which runs write snapshots. NOT part of the run key.
struct RunSettings : JobSettings {
  // q_inf averaging window [plateau_start, plateau_end] in simulated seconds. load_sweep always
  // resolves them: the file's values, else plateau_end = duration and plateau_start = the start
  // of the last third of [0, plateau_end]. -1 only in a default-constructed RunSettings.
  double plateau_start = -1;
  double plateau_end = -1;
  // [run] snapshot_ratios: the density ratios whose runs write the snapshots of snapshot_times
  // and snapshot_interval; empty = every run.
  std::vector<double> snapshot_ratios;
};

struct RunSpec {
  SimulationParams params;  // fully defaulted; numerics.threads left 0 (not part of the key)
  std::string key;          // params_hash(params): the run key
  double density_ratio;     // small density / large density
  int replica;              // 0-based replica index (scene.seed = particles.seed + replica)
  // Extra axis values by canonical key (engine/param_table.cpp), sorted by key, e.g.
  // {"numerics.stiffness_scale", 0.5}, {"numerics.integrator", "predictor_verlet"},
  // {"contact.rotation", false}.
  std::vector<std::pair<std::string, AxisValue>> axes;
};

struct Sweep {
  std::filesystem::path file;  // absolute, lexically normal path of the sweep file
  std::string text;            // the file's text, verbatim
  std::string name;            // [study] name (default: the file name without extension)
  // [study] output resolved to an absolute path: relative paths are taken from the sweep
  // file's directory (default "<name>-results").
  std::filesystem::path output_dir;
  int jobs = 1, threads = 1;  // [study] defaults for --jobs / --threads
  RunSettings run;
  // The expanded grid in canonical order: density ratio ascending, then the extra axes (by
  // canonical key, values ascending), then replica; independent of how the file is written.
  std::vector<RunSpec> runs;
};

// Every message starts with the sweep file's path (as given), then ":line:column" where a
// place in the file is to blame, and says what is allowed. Callers exit with code 2.
class SweepError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads, validates and expands a sweep file; touches nothing on disk. Throws SweepError.
Sweep load_sweep(const std::filesystem::path& file);

// A run parameter's row in the tables of docs/sweep-files.md, generated from the engine's
// parameter table: `cells` is "| `radius` | 0.035 | m | > 0 |" (key, default, unit, allowed);
// the meaning that follows in the doc is the doc's own. A test compares the doc with these.
struct ParameterDocRow {
  std::string table;  // the sweep file's table, "drum"
  std::string key;    // the key within it, "radius"
  std::string cells;
};
std::vector<ParameterDocRow> parameter_doc_rows();

// Every dotted key a sweep file accepts outside [sweep.axes] (e.g. "drum.radius"), by table in
// the order of docs/sweep-files.md: a table's settings, then its run parameters.
std::vector<std::string> sweep_file_keys();

}  // namespace segwave
