// segwave_synthetic_db OUT.sqlite: writes a small synthetic results database (ratios 0.5, 1, 2,
// two replicas each, plus a running and a pending run) for the plot scripts and their smoke test.
//
// segwave_synthetic_db --paper OUT_DIR: writes a synthetic paper study as a study's output
// directory (results.sqlite, runs/<key>/params.txt, and snapshots at the Fig. 4 times for
// ratio 0.5) built to contain the paper's findings (tests/db/synthetic_paper.h), and
// OUT_DIR/truth.json: the answers it was built to contain, for the results pipeline's test.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "database.h"
#include "format.h"
#include "snapshot.h"
#include "synthetic.h"
#include "synthetic_paper.h"

namespace {

using namespace segwave;
using namespace segwave::db;
namespace fs = std::filesystem;

void write_file(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + file.string());
}

std::string num(double v) { return std::isfinite(v) ? format_number(v) : "null"; }

// The plain study of the plot smoke test.
void write_plain(const fs::path& file) {
  fs::remove(file);
  Database db(file);
  db.upsert_study("synthetic", "synthetic.toml", "[study]\nname = \"synthetic\"\n");
  for (const double ratio : {0.5, 1.0, 2.0})
    for (int64_t replica = 0; replica < 2; ++replica) {
      const RunRow run = test::synthetic_run(ratio, replica, test::synthetic_key(ratio, replica));
      db.ingest_run(run, test::synthetic_log(ratio, run.seed), PlateauWindow{40.0, 60.0});
    }
  RunRow running = test::synthetic_run(3.0, 0, test::synthetic_key(3.0, 0));
  running.status = RunStatus::running;
  running.step = 200000;
  running.time = 20.0;
  db.ingest_run(running, test::synthetic_log(3.0, running.seed, 41), PlateauWindow{40.0, 60.0});
  RunRow pending = test::synthetic_run(0.25, 0, test::synthetic_key(0.25, 0));
  pending.status = RunStatus::pending;
  pending.step = 0;
  pending.time = 0;
  db.upsert_run(pending);
}

// Mean over the plateau samples and the slices of the design's noise-free q_excess.
double design_excess_inf(const test::SyntheticDesign& d) {
  double sum = 0;
  int n = 0;
  for (int i = 0; i < test::kPaperSamples; ++i) {
    const double t = i * test::kPaperInterval;
    if (t < test::kPlateauStart - 1e-9 || t > test::kPlateauEnd + 1e-9) continue;
    for (int k = 0; k < test::kSyntheticSlices; ++k) {
      const double z = -test::kSyntheticLength / 2 + (k + 0.5) * test::kSyntheticSliceWidth;
      const test::SyntheticSlice c = d.slice(t, z);
      sum += c.one_species ? 0.0 : std::max(0.0, (c.q - test::kSyntheticFloor) / (1.0 - test::kSyntheticFloor));
      ++n;
    }
  }
  return sum / n;
}

void write_paper(const fs::path& dir) {
  namespace t = segwave::db::test;
  fs::remove_all(dir);
  fs::create_directories(dir / "runs");
  Database db(Database::file_in(dir));
  db.upsert_study("synthetic-paper", "synthetic-paper.toml",
                  "[study]\nname = \"synthetic-paper\"\n[sweep]\ndensity_ratio = [0.25, 0.5, 0.75, 1, 1.5, 2, 2.5, 3]\n");
  std::ostringstream excess, angle;
  std::vector<std::pair<double, double>> excess_by_ratio;
  for (const double ratio : t::kPaperRatios) {
    const int64_t replicas = ratio == 0.5 || ratio == 2.0 ? 2 : 1;
    double excess_sum = 0;
    for (int64_t replica = 0; replica < replicas; ++replica) {
      const SimulationParams p = t::paper_params(ratio, replica);
      const std::string key = params_hash(p);
      RunRow run = t::synthetic_run(ratio, replica, key);
      run.seed = p.scene.seed;
      run.params_text = canonical_text(p);
      const fs::path run_dir = dir / "runs" / key;
      fs::create_directories(run_dir);
      write_file(run_dir / "params.txt", run.params_text);
      const t::SyntheticDesign design = t::paper_design(ratio, replica);
      db.ingest_run(run, t::designed_log(design, run.seed, t::kPaperSamples, t::kPaperInterval),
                    PlateauWindow{t::kPlateauStart, t::kPlateauEnd});
      excess_sum += design_excess_inf(design);
      if (ratio == 0.5 && replica == 0) {
        for (const double time : t::kSnapshotTimes)
          write_snapshot(run_dir / "snapshots", t::paper_snapshot(p, time, std::llround(time / 4e-6)));
        write_xdmf_series(run_dir / "snapshots");
      }
    }
    excess_by_ratio.emplace_back(ratio, excess_sum / replicas);
    excess << (excess.tellp() > 0 ? ", " : "") << '"' << format_number(ratio) << "\": " << num(excess_sum / replicas);
    angle << (angle.tellp() > 0 ? ", " : "") << '"' << format_number(ratio)
          << "\": " << num(t::paper_design(ratio, 0).angle_of_repose);
  }
  // The boundary: where the design's q_excess_inf first crosses halfway between its least and
  // largest values.
  double top = 0, least = 1, boundary = NAN;
  for (const auto& [r, v] : excess_by_ratio) top = std::max(top, v), least = std::min(least, v);
  const double level = (top + least) / 2;
  for (std::size_t i = 1; i < excess_by_ratio.size() && std::isnan(boundary); ++i) {
    const auto [r0, v0] = excess_by_ratio[i - 1];
    const auto [r1, v1] = excess_by_ratio[i];
    if (v0 < level && v1 >= level) boundary = r0 + (level - v0) / (v1 - v0) * (r1 - r0);
  }
  std::ostringstream t90, t50;
  for (int k = 0; k < t::kSyntheticSlices; ++k) {
    const double z = -t::kSyntheticLength / 2 + (k + 0.5) * t::kSyntheticSliceWidth;
    const double delay = std::abs(z) / t::kMixingSpeed;
    t90 << (k ? ", " : "") << num(delay + t::kRiseTime * std::log(10.0));
    t50 << (k ? ", " : "") << num(delay + t::kRiseTime * std::log(2.0));
  }
  std::ostringstream j;
  j << "{\n"
    << "  \"what\": \"the answers tests/db/synthetic_paper.h built into this study\",\n"
    << "  \"sample_interval\": " << num(t::kPaperInterval) << ",\n"
    << "  \"plateau\": [" << num(t::kPlateauStart) << ", " << num(t::kPlateauEnd) << "],\n"
    << "  \"slice_width\": " << num(t::kSyntheticSliceWidth) << ",\n"
    << "  \"q_excess_inf\": {" << excess.str() << "},\n"
    << "  \"boundary\": " << num(boundary) << ",\n"
    << "  \"least_segregation\": 0.5,\n"
    << "  \"largest_segregation\": 2,\n"
    << "  \"angle_of_repose\": {" << angle.str() << "},\n"
    << "  \"rise\": {\"ratio\": 2, \"t90\": [" << t90.str() << "], \"t50\": [" << t50.str()
    << "], \"t50_per_distance\": " << num(1.0 / t::kMixingSpeed) << "},\n"
    << "  \"wave\": {\"ratio\": 0.5, \"start\": " << num(t::kWaveStart) << ", \"start_z\": "
    << num(-t::kSyntheticSliceWidth / 2) << ", \"arrival\": " << num(t::arrival_design(0.5))
    << ", \"speed\": " << num(-t::tip_speed(0.5)) << ", \"dissolved\": " << num(t::dissolved_design(0.5))
    << ", \"recorded_front_arrives\": [true, false], \"right_half_wave\": false},\n"
    << "  \"fig4\": {\"z\": [-0.0275, -0.0175, -0.0075],\n"
    << "    \"1.3\": {\"core_at\": [false, true, true], \"core_far\": " << num(t::kTongueTip13)
    << ", \"core_near\": 0, \"top_large\": 0},\n"
    << "    \"10.3\": {\"core_at\": [true, false, false], \"core_far\": " << num(t::kCore103Far)
    << ", \"core_near\": " << num(t::kCore103Near) << "},\n"
    << "    \"30.5\": {\"core_at\": [false, false, false], \"core_far\": null, \"core_near\": null}}\n"
    << "}\n";
  write_file(dir / "truth.json", j.str());
}

}  // namespace

int main(int argc, char** argv) {
  const bool paper = argc == 3 && std::string(argv[1]) == "--paper";
  if (argc != 2 && !paper) {
    std::fprintf(stderr, "usage: segwave_synthetic_db OUT.sqlite | --paper OUT_DIR\n");
    return 2;
  }
  try {
    if (paper)
      write_paper(argv[2]);
    else
      write_plain(argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "segwave_synthetic_db: %s\n", e.what());
    return 1;
  }
  return 0;
}
