// A run past the stability bound, as a user meets it (docs/physics.md, "Where methods fail"):
// refused up front with the limit and the largest stable dt; with numerics.allow_unstable_dt
// it runs, the blow-up detector stops it naming the step, the particle and the quantity, the
// worker exits 3, and no checkpoint of the failed state (or after it) is written.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "checkpoint.h"
#include "process.h"
#include "scene.h"
#include "tiny_drum.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

// The tiny drum of the worker tests at N = steps_per_contact.
SimulationParams tiny_drum(double steps_per_contact, bool allow_unstable) {
  SimulationParams p = e2e::tiny_drum();
  p.numerics.steps_per_contact = steps_per_contact;
  p.numerics.allow_unstable_dt = allow_unstable;
  return p;
}

// N = 1.75: omega0 dt = 1.80 for the stiffest pair (small-small), past velocity Verlet's
// single-contact limit 1.687 and the dense drum's failure near 1.5 (`study stability`).
constexpr double kUnstableN = 1.75;

fs::path fresh_dir(const std::string& name, const SimulationParams& p) {
  const fs::path d = fs::path(SEGWAVE_TEST_TMP) / "unstable" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  std::ofstream(d / "params.txt") << canonical_text(p);
  return d;
}

std::vector<int64_t> checkpoint_steps(const fs::path& dir) {
  std::vector<int64_t> steps;
  for (const fs::path& f : CheckpointStore(dir).list()) {
    const std::string name = f.filename().string();  // checkpoint-<step>.h5
    steps.push_back(std::stoll(name.substr(name.find('-') + 1)));
  }
  return steps;
}

int run_worker(const fs::path& dir, double checkpoint_interval) {
  return e2e::wait_exit(e2e::spawn({SEGWAVE_STUDY_BINARY, "worker", dir.string(), "--duration", "0.05",
                                    "--checkpoint-interval", std::to_string(checkpoint_interval), "--checkpoint-wall",
                                    "0", "--keep", "1000", "--threads", "1"},
                                   (dir / "worker.out").string()));
}

}  // namespace

TEST(UnstableRun, IsRefusedWithTheLimitAndTheLargestStableDtAndWritesNothing) {
  const fs::path dir = fresh_dir("refused", tiny_drum(kUnstableN, false));
  EXPECT_EQ(run_worker(dir, 0.001), 2);
  const std::string out = e2e::slurp((dir / "worker.out").string());
  EXPECT_NE(out.find("violates the normal contact"), std::string::npos) << out;
  EXPECT_NE(out.find("the largest stable dt is "), std::string::npos) << out;
  EXPECT_NE(out.find("numerics.allow_unstable_dt"), std::string::npos) << out;
  EXPECT_TRUE(checkpoint_steps(dir).empty()) << "a refused run wrote a checkpoint";
}

// The run starts from a bed settled at the default N (written as its step-0 checkpoint, as the
// worker writes one after settling), then takes steps at N = 1.75 with checkpoints every two.
TEST(UnstableRun, WithTheOverrideStopsAsBlownUpNamingStepAndParticleWithNoCheckpointAfterIt) {
  const SimulationParams unstable = tiny_drum(kUnstableN, true);
  const fs::path dir = fresh_dir("blown-up", unstable);
  Simulation settled = build_scene(tiny_drum(20, false));
  SimulationState start = settled.state();
  start.params = unstable;
  CheckpointStore(dir, 1000).write(start);
  const double dt = Simulation(SimulationState(start)).constants().dt;

  EXPECT_EQ(run_worker(dir, 2.0 * dt), 3);
  const std::string out = e2e::slurp((dir / "worker.out").string());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("simulation blew up at step ([0-9]+) \\(t = [^)]+\\): particle id "
                                                   "[0-9]+ \\((small|large)\\)")))
      << out;
  const int64_t blown = std::stoll(m[1]);
  EXPECT_TRUE(out.find("overlap") != std::string::npos || out.find("not finite") != std::string::npos ||
              out.find("outside the drum") != std::string::npos)
      << "the quantity is named: " << out;
  const std::vector<int64_t> steps = checkpoint_steps(dir);
  ASSERT_GE(steps.size(), 3u) << "the run must have checkpointed before it failed, or the test shows nothing";
  for (int64_t s : steps) EXPECT_LT(s, blown) << "a checkpoint at or after the failed step " << blown;
  // The newest checkpoint is a healthy state the run can be looked at (or resumed) from.
  std::vector<std::string> warnings;
  const auto newest = CheckpointStore(dir).load_newest(params_hash(unstable), warnings);
  ASSERT_TRUE(newest.has_value());
  EXPECT_TRUE(warnings.empty());
  for (std::size_t i = 0; i < newest->size(); ++i) {
    ASSERT_TRUE(std::isfinite(newest->position[i].sum()) && std::isfinite(newest->velocity[i].sum()));
    EXPECT_LT(std::hypot(newest->position[i].x(), newest->position[i].y()), unstable.drum.radius);
  }
}
