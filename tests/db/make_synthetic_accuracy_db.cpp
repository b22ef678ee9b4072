// segwave_synthetic_accuracy_db OUT_DIR: writes two small synthetic results databases for the
// speed-accuracy scripts and their smoke test (tests/db/speed_accuracy_smoke.sh):
//   OUT_DIR/reference.sqlite  one setting (steps_per_contact 100), ratios 0.5 and 2, 3 replicas;
//   OUT_DIR/steps.sqlite      steps_per_contact 5, 10 and 20, the same ratios and replicas;
//   OUT_DIR/reference-more.sqlite  the reference's setting with seeds 4, 5, 6 (its logs those of
//                             seeds 1, 2, 3): a reference split over two studies.
// The logs are those of synthetic.h with the same seeds per replica, so every metric agrees with
// the reference except the angle of repose, which a setting offsets by 0.5, 0.25 and 0.005 degrees:
// about 16, 8 and 0.2 combined standard errors of its replica means (the per-run noise of the
// late-half mean is about 0.04 degrees). With 3 replicas a side (4 degrees of freedom) 8 standard
// errors is a normal-equivalent z of 3.2, beyond the verdict's family-wise bound (2.96 for 16
// headline metrics); 3 would be 2.05, inside it. Cost: wall seconds and steps in proportion to N.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include "database.h"
#include "synthetic.h"

namespace {

using namespace segwave::db;

void write(const std::filesystem::path& file, const std::vector<std::pair<int, double>>& settings, int64_t first_seed = 1) {
  std::filesystem::remove(file);
  Database db(file);
  db.upsert_study(file.stem().string(), file.stem().string() + ".toml", "[study]\n");
  for (const auto& [n, offset] : settings)
    for (const double ratio : {0.5, 2.0})
      for (int64_t replica = 0; replica < 3; ++replica) {
        RunRow run = test::synthetic_run(ratio, replica, test::synthetic_key(ratio + 1000.0 * n, replica + first_seed - 1));
        run.seed = static_cast<uint64_t>(replica + first_seed);
        run.params_text = "numerics.steps_per_contact = " + std::to_string(n) + "\nscene.seed = " +
                          std::to_string(run.seed) + "\nscene.small.density = " + std::to_string(1300.0 * ratio) +
                          "\n";
        run.axes_json = "{\"numerics.steps_per_contact\":" + std::to_string(n) + "}";
        run.total_steps = run.step = 6000 * n;
        run.wall_seconds = 36.0 * n;
        segwave::ObservationLog log = test::synthetic_log(ratio, static_cast<uint64_t>(replica + 1));
        for (double& a : log[segwave::obs("angle_of_repose")]) a += offset;  // NaN (the first sample) stays NaN
        db.ingest_run(run, log, PlateauWindow{40.0, 60.0});
      }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: segwave_synthetic_accuracy_db OUT_DIR\n");
    return 2;
  }
  try {
    const std::filesystem::path dir = argv[1];
    std::filesystem::create_directories(dir);
    write(dir / "reference.sqlite", {{100, 0.0}});
    write(dir / "steps.sqlite", {{5, 0.5}, {10, 0.25}, {20, 0.005}});
    write(dir / "reference-more.sqlite", {{100, 0.0}}, /*first_seed=*/4);  // 3 more replicas of the reference
  } catch (const std::exception& e) {
    std::fprintf(stderr, "segwave_synthetic_accuracy_db: %s\n", e.what());
    return 1;
  }
  return 0;
}
