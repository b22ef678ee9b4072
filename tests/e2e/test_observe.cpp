// `study observe` as a user runs it: on a run's snapshot it reads exactly what the run recorded
// at that step; on the same particles written as a LAMMPS data or dump file, exactly the same;
// bad input is refused with a message naming the option or the atom.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "checkpoint.h"
#include "format.h"
#include "observations.h"
#include "process.h"
#include "snapshot.h"
#include "tiny_drum.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

// A tiny drum whose middle slice [-2, 2] mm straddles the interface: both species in it at t = 0.
SimulationParams tiny_drum() {
  SimulationParams p = e2e::tiny_drum();
  p.scene.species[kSmall].density = 0.5 * p.scene.species[kLarge].density;
  p.scene.seed = 17;
  p.observe.segregation.slice_width = 0.004;
  p.observe.segregation.min_species_count = 1;
  return p;
}

// CSV text -> rows of fields (no quoting needed for numbers).
std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::stringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::stringstream ls(line);
    std::string field;
    while (std::getline(ls, field, ',')) row.push_back(field);
    if (!line.empty() && line.back() == ',') row.emplace_back();
    rows.push_back(row);
  }
  return rows;
}

struct ObservedRun {
  fs::path dir;
  SimulationState final_state;  // newest checkpoint: its log holds every sample
  SimulationState settled;      // the step-0 checkpoint: the settled bed and sample 0
};

// One worker run with a snapshot at every sample, all checkpoints kept.
const ObservedRun& observed_run() {
  static ObservedRun r = [] {
    ObservedRun out;
    // One per test process (CTest runs each test in its own process, two at a time).
    out.dir = fs::path(SEGWAVE_TEST_TMP) / "e2e" / ("observe-run-" + std::to_string(::getpid()));
    fs::remove_all(out.dir);
    fs::create_directories(out.dir);
    std::ofstream(out.dir / "params.txt") << canonical_text(tiny_drum());
    const int code = e2e::wait_exit(e2e::spawn(
        {SEGWAVE_STUDY_BINARY, "worker", out.dir.string(), "--duration", "0.02", "--checkpoint-interval", "0.01",
         "--checkpoint-wall", "0", "--keep", "100", "--threads", "1", "--snapshot-interval", "0.005"},
        (out.dir / "worker.out").string()));
    if (code != 0) throw std::runtime_error("worker failed: " + e2e::slurp(out.dir / "worker.out"));
    const auto files = CheckpointStore(out.dir, 100).list();
    out.settled = read_checkpoint(files.front());
    out.final_state = read_checkpoint(files.back());
    return out;
  }();
  return r;
}

std::string observe(const std::vector<std::string>& args, const fs::path& out, int* code = nullptr) {
  std::vector<std::string> argv = {SEGWAVE_STUDY_BINARY, "observe"};
  argv.insert(argv.end(), args.begin(), args.end());
  fs::remove(out);  // the child appends
  const int rc = e2e::wait_exit(e2e::spawn(argv, out.string()));
  if (code) *code = rc;
  return e2e::slurp(out);
}

// Every per-slice field of `csv` equals the log's value at sample `m` (shortest round-trip
// decimals: equal text = equal bits).
void expect_slices_match(const std::string& csv, const ObservationLog& log, std::size_t m) {
  const auto rows = parse_csv(csv);
  ASSERT_EQ(rows.size(), log.slices() + 1) << csv;
  const auto& header = rows[0];
  ASSERT_GE(header.size(), 9u);
  EXPECT_EQ(std::vector<std::string>(header.begin(), header.begin() + 9),
            (std::vector<std::string>{"z", "n_small", "n_large", "q", "q_floor", "q_floor_sd", "q_excess", "c_large",
                                      "mixing_index"}));
  for (std::size_t k = 0; k < log.slices(); ++k) {
    EXPECT_EQ(rows[k + 1][0], db::format_number(log.slice_z[k]));
    for (std::size_t c = 1; c < header.size(); ++c) {
      const std::size_t i = find_observable(header[c]);
      ASSERT_LT(i, kObservableCount) << header[c];
      const double v = log.columns[i][m * log.slices() + k];
      EXPECT_EQ(rows[k + 1][c], std::isfinite(v) ? db::format_number(v) : std::string()) << header[c] << " slice " << k;
    }
  }
}

// The state as a LAMMPS data file (atom_style sphere, ids = segwave id + 1, type = species + 1).
void write_data_file(const SimulationState& s, const fs::path& file) {
  std::ofstream out(file);
  out << "segwave state as LAMMPS data\n\n" << s.size() << " atoms\n2 atom types\n\n"
      << "-0.011 0.011 xlo xhi\n-0.011 0.011 ylo yhi\n-0.011 0.011 zlo zhi\n\nAtoms # sphere\n\n";
  char line[256];
  for (std::size_t i = 0; i < s.size(); ++i) {
    std::snprintf(line, sizeof line, "%d %d %.17g %.17g %.17g %.17g %.17g\n", s.id[i] + 1, s.species[i] + 1,
                  2 * s.radius[i], s.params.scene.species[s.species[i]].density, s.position[i].x(), s.position[i].y(),
                  s.position[i].z());
    out << line;
  }
  out << "\nVelocities\n\n";
  for (std::size_t i = 0; i < s.size(); ++i) {
    std::snprintf(line, sizeof line, "%d %.17g %.17g %.17g %.17g %.17g %.17g\n", s.id[i] + 1, s.velocity[i].x(),
                  s.velocity[i].y(), s.velocity[i].z(), s.omega[i].x(), s.omega[i].y(), s.omega[i].z());
    out << line;
  }
}

// The same as one frame of a text dump, in reverse id order (a dump is in any order).
void write_dump_file(const SimulationState& s, const fs::path& file, int64_t timestep) {
  std::ofstream out(file);
  out << "ITEM: TIMESTEP\n" << timestep - 1000 << "\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n"
      << "-0.011 0.011\n-0.011 0.011\n-0.011 0.011\nITEM: ATOMS id type x y z\n1 1 0 0 0\n";  // an earlier frame
  out << "ITEM: TIMESTEP\n" << timestep << "\nITEM: NUMBER OF ATOMS\n" << s.size()
      << "\nITEM: BOX BOUNDS ff ff ff\n-0.011 0.011\n-0.011 0.011\n-0.011 0.011\n"
      << "ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz\n";
  char line[320];
  for (std::size_t j = s.size(); j-- > 0;) {
    std::snprintf(line, sizeof line, "%d %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                  s.id[j] + 1, s.species[j] + 1, s.radius[j], s.position[j].x(), s.position[j].y(), s.position[j].z(),
                  s.velocity[j].x(), s.velocity[j].y(), s.velocity[j].z(), s.omega[j].x(), s.omega[j].y(),
                  s.omega[j].z());
    out << line;
  }
}

// The analysis options that make a LAMMPS file observed as tiny_drum() records.
std::vector<std::string> lammps_options(const SimulationState& s) {
  return {"--drum-radius", "0.01", "--drum-length", "0.02", "--slice-width", "0.004", "--min-species-count", "1",
          "--seed", "17", "--step", std::to_string(s.step), "--format", "csv"};
}

}  // namespace

TEST(Observe, ASnapshotOfARunReadsExactlyWhatTheRunRecordedAtThatStep) {
  const ObservedRun& r = observed_run();
  const ObservationLog& log = r.final_state.observations;
  ASSERT_GE(log.samples(), 4u);
  const auto snapshots = list_snapshots(r.dir / "snapshots");
  ASSERT_EQ(snapshots.size(), log.samples());  // one at every sample
  for (const std::size_t m : {std::size_t{0}, log.samples() - 1}) {
    const std::string csv = observe({snapshots[m].string(), "--format", "csv"}, r.dir / "observe.csv");
    expect_slices_match(csv, log, m);
  }
  // The JSON summary: the per-sample observables of the same step.
  const std::size_t last = log.samples() - 1;
  const std::string json = observe({snapshots[last].string(), "--format", "json"}, r.dir / "observe.json");
  for (const char* name : {"q_mean", "q_floor_mean", "q_excess_mean", "front", "angle_of_repose", "bed_height",
                           "interface_width", "mixing_index_drum", "flowing_layer_thickness", "surface_speed"}) {
    const double v = log[ObservableId{find_observable(name)}][last];
    EXPECT_NE(json.find("\"" + std::string(name) + "\": " + db::format_number(v)), std::string::npos)
        << name << " = " << db::format_number(v) << "\n" << json;
  }
  EXPECT_NE(json.find("\"kinetic_energy\": null"), std::string::npos);  // snapshots hold no spins
  EXPECT_NE(json.find("\"slices\": ["), std::string::npos);
}

TEST(Observe, TheSameParticlesAsALammpsDataOrDumpFileReadTheSame) {
  const ObservedRun& r = observed_run();
  const SimulationState& s = r.settled;
  ASSERT_EQ(s.step, 0);
  write_data_file(s, r.dir / "settled.data");
  expect_slices_match(observe([&] {
                        auto a = lammps_options(s);
                        a.insert(a.begin(), (r.dir / "settled.data").string());
                        return a;
                      }(),
                              r.dir / "data.csv"),
                      s.observations, 0);
  write_dump_file(s, r.dir / "settled.dump", 5000);
  expect_slices_match(observe([&] {
                        auto a = lammps_options(s);
                        a.insert(a.begin(), (r.dir / "settled.dump").string());
                        return a;
                      }(),
                              r.dir / "dump.csv"),
                      s.observations, 0);
  // By type instead of radius: the same species.
  auto by_type = lammps_options(s);
  by_type.insert(by_type.begin(), {(r.dir / "settled.dump").string(), "--species-by", "type", "--small-types", "1"});
  expect_slices_match(observe(by_type, r.dir / "type.csv"), s.observations, 0);
  // The data file carries spins and densities: the kinetic energy is the run's.
  auto json_args = lammps_options(s);
  json_args.back() = "json";
  json_args.insert(json_args.begin(), (r.dir / "settled.data").string());
  const std::string json = observe(json_args, r.dir / "data.json");
  EXPECT_NE(json.find("\"kinetic_energy\": " + db::format_number(s.observations[obs("kinetic_energy")][0])),
            std::string::npos)
      << json;
}

TEST(Observe, BadInputIsRefusedWithAMessageNamingTheProblem) {
  const ObservedRun& r = observed_run();
  write_data_file(r.settled, r.dir / "bad.data");
  int code = 0;
  std::string out = observe({(r.dir / "bad.data").string()}, r.dir / "bad1.out", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("--drum-radius"), std::string::npos) << out;
  out = observe({(r.dir / "bad.data").string(), "--drum-radius", "0.005", "--drum-length", "0.02"}, r.dir / "bad2.out",
                &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("lies outside the drum"), std::string::npos) << out;
  out = observe({(r.dir / "missing.h5").string()}, r.dir / "bad3.out", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("no such file"), std::string::npos) << out;
  const auto snapshots = list_snapshots(r.dir / "snapshots");
  out = observe({snapshots.front().string(), "--format", "xml"}, r.dir / "bad4.out", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("--format"), std::string::npos) << out;
  out = observe({snapshots.front().string(), "--rings", "0"}, r.dir / "bad5.out", &code);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("--rings = 0: must be in [1, 1000]"), std::string::npos) << out;
  // Every analysis option is checked against the parameter table's range, with the option's name.
  const std::pair<std::vector<std::string>, std::string> bad_options[] = {
      {{"--slice-width", "0.5"}, "--slice-width = 0.5: must be in (0, drum.length] [m]"},
      {{"--front-threshold", "1.5"}, "--front-threshold = 1.5: must be in (0, 1)"},
      {{"--shuffles", "1"}, "--shuffles = 1: must be in [2, 10000]"},
      {{"--min-species-count", "0"}, "--min-species-count = 0: must be >= 1"},
      {{"--penetration-fraction", "0"}, "--penetration-fraction = 0: must be in (0, 1)"},
  };
  for (const auto& [args, message] : bad_options) {
    std::vector<std::string> all = {snapshots.front().string()};
    all.insert(all.end(), args.begin(), args.end());
    out = observe(all, r.dir / "bad-option.out", &code);
    EXPECT_EQ(code, 2) << out;
    EXPECT_NE(out.find(message), std::string::npos) << out;
  }
  std::ofstream(r.dir / "text.dump") << "ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n2\n";
  out = observe({(r.dir / "text.dump").string(), "--drum-radius", "0.01", "--drum-length", "0.02"}, r.dir / "bad6.out",
                &code);
  EXPECT_NE(code, 0);
  EXPECT_NE(out.find("text.dump:4: the file ends where ITEM: BOX BOUNDS was expected"), std::string::npos) << out;
}

TEST(Observe, ListPrintsTheRegistry) {
  const fs::path out = fs::path(SEGWAVE_TEST_TMP) / ("observe-list-" + std::to_string(::getpid()) + ".csv");
  const std::string csv = observe({"--list", "--format", "csv"}, out);
  fs::remove(out);
  EXPECT_EQ(csv.rfind("name,shape,unit,summary,front_query,meaning\n", 0), 0u) << csv;
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')), kObservableCount + 1);
  EXPECT_NE(csv.find("\nq_excess,per slice,"), std::string::npos);
}
