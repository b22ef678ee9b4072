#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "params.h"
#include "presets.h"
#include "sweep.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

const fs::path kRepo = fs::path(__FILE__).parent_path().parent_path().parent_path();

// A fresh directory per test, removed afterwards.
class SweepFile : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "-" + info->name();
    std::replace(name.begin(), name.end(), '/', '_');
    dir_ = fs::temp_directory_path() / ("segwave-sweep-" + std::to_string(::getpid()) + "-" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::permissions(dir_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(dir_, ec);
  }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  Sweep load(const std::string& text, const std::string& name = "s.toml") { return load_sweep(write(name, text)); }
  // The SweepError message of loading `text`, or "" when it loads.
  std::string error_of(const std::string& text, const std::string& name = "bad.toml") {
    try {
      load_sweep(write(name, text));
    } catch (const SweepError& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

std::vector<std::string> keys(const Sweep& s) {
  std::vector<std::string> out;
  for (const RunSpec& r : s.runs) out.push_back(r.key);
  return out;
}

std::map<std::string, std::string> canonical_map(const SimulationParams& p) {
  std::map<std::string, std::string> kv;
  std::istringstream in(canonical_text(p));
  for (std::string line; std::getline(in, line);) {
    const std::size_t eq = line.find(" = ");
    kv[line.substr(0, eq)] = line.substr(eq + 3);
  }
  return kv;
}

SimulationParams paper(double ratio) { return preset_params("paper", ratio); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// The example sweep files.

TEST_F(SweepFile, Fig2ExampleIsThePapersSceneOverEightRatios) {
  const Sweep s = load_sweep(kRepo / "examples" / "fig2.toml");
  EXPECT_EQ(s.name, "fig2");
  EXPECT_EQ(s.output_dir, (kRepo / "examples" / "fig2-results").lexically_normal());
  // Eight ratios, a second replica (seed 2) at 0.5 and at 2 (issue 12).
  const std::vector<std::pair<double, int>> runs = {{0.25, 0}, {0.5, 0}, {0.5, 1}, {0.75, 0}, {1.0, 0},
                                                    {1.5, 0},  {2.0, 0}, {2.0, 1}, {2.5, 0},  {3.0, 0}};
  ASSERT_EQ(s.runs.size(), runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    EXPECT_EQ(s.runs[i].density_ratio, runs[i].first);
    EXPECT_EQ(s.runs[i].replica, runs[i].second);
    // Every value written is the paper's (the preset's), but the steps per contact: the
    // speed-accuracy chart's choice, 10 (docs/speed-accuracy.md), where the engine's default is 20.
    SimulationParams expected = paper(runs[i].first);
    expected.numerics.steps_per_contact = 10;
    expected.scene.seed += static_cast<uint64_t>(runs[i].second);
    EXPECT_EQ(s.runs[i].key, params_hash(expected));
  }
  EXPECT_EQ(s.run.duration, 60.0);
  EXPECT_EQ(s.run.plateau_start, 40.0);
  EXPECT_EQ(s.run.plateau_end, 60.0);
}

TEST_F(SweepFile, QuickExampleDrawsACurveAcrossBothRegionsInASmallDrumAtTheChosenSetting) {
  const Sweep s = load_sweep(kRepo / "examples" / "quick.toml");
  std::set<double> ratios;
  for (const RunSpec& r : s.runs) ratios.insert(r.density_ratio);
  // At least 4 ratios spanning region B (below 0.8), the boundary and region A (issue 11).
  EXPECT_GE(ratios.size(), 4u);
  EXPECT_TRUE(ratios.count(0.5) && ratios.count(2.0));
  EXPECT_LT(*ratios.begin(), 0.8);
  EXPECT_GT(*ratios.rbegin(), 1.0);
  EXPECT_EQ(s.runs.size(), ratios.size()) << "one replica each: the 10-minute budget";
  for (const RunSpec& r : s.runs) {
    // The chart's setting, the paper's stiffness (docs/speed-accuracy.md).
    EXPECT_EQ(r.params.numerics.stiffness_scale, 1.0);
    EXPECT_EQ(r.params.numerics.steps_per_contact, 10.0);
    EXPECT_EQ(r.params.numerics.integrator, Integrator::velocity_verlet);
    EXPECT_GE(r.params.drum.radius, 0.012);
    EXPECT_LE(r.params.drum.radius, 0.015);
    EXPECT_EQ(r.params.scene.species[kLarge].diameter, 0.003);
    EXPECT_EQ(r.params.scene.species[kSmall].diameter, 0.002);
  }
}

TEST_F(SweepFile, TinyExampleIsThreeRatiosInATinyDrum) {
  const Sweep s = load_sweep(kRepo / "examples" / "tiny.toml");
  ASSERT_EQ(s.runs.size(), 3u);
  EXPECT_EQ(s.run.duration, 0.05);
  for (const RunSpec& r : s.runs) {
    EXPECT_EQ(r.params.drum.radius, 0.010);
    EXPECT_EQ(r.params.drum.length, 0.020);
    EXPECT_EQ(r.params.scene.n_total, 0);
    EXPECT_EQ(r.params.scene.settle_speed_fraction, 0.03);
    EXPECT_EQ(r.params.observe.sample_interval, 0.005);
  }
}

// ---------------------------------------------------------------------------------------------
// Defaults, identity, expansion.

TEST_F(SweepFile, UnwrittenKeysTakeThePapersDefaults) {
  const Sweep s = load("[sweep]\ndensity_ratio = [0.5]\n", "my-study.toml");
  ASSERT_EQ(s.runs.size(), 1u);
  EXPECT_EQ(canonical_text(s.runs[0].params), canonical_text(paper(0.5)));
  EXPECT_EQ(s.runs[0].key, params_hash(s.runs[0].params));
  EXPECT_EQ(s.runs[0].params.scene.species[kSmall].density, 650.0);
  EXPECT_EQ(s.name, "my-study");
  EXPECT_EQ(s.output_dir, dir_ / "my-study-results");
  EXPECT_EQ(s.file, dir_ / "my-study.toml");
  EXPECT_EQ(s.text, "[sweep]\ndensity_ratio = [0.5]\n");
  EXPECT_EQ(s.jobs, 1);
  EXPECT_EQ(s.threads, 1);
  EXPECT_EQ(s.run.duration, 60.0);
  EXPECT_EQ(s.run.keep, 3);
  EXPECT_EQ(s.run.plateau_start, 40.0);  // the last third of the duration
  EXPECT_EQ(s.run.plateau_end, 60.0);
}

TEST_F(SweepFile, RunKeysDoNotDependOnFormattingOrder) {
  const Sweep a = load(R"(
[drum]
radius = 0.02
length = 0.04
[particles]
large_density = 1300
n_total = 0
[run]
duration = 60
[sweep]
density_ratio = [0.5, 2]
)");
  const Sweep b = load(R"(
# the same study, written differently
particles.n_total = 0         # dotted keys are the same table
particles.large_density = 1.3e3
[sweep]
density_ratio = [2.0, 5e-1]   # other order, other spelling
[run]
duration = 60.0
[drum]
length = 4e-2
radius = 0.020
)");
  ASSERT_EQ(a.runs.size(), 2u);
  EXPECT_EQ(keys(a), keys(b));
}

TEST_F(SweepFile, RunSettingsAreNotPartOfTheKey) {
  const Sweep a = load("[run]\nduration = 10\n[sweep]\ndensity_ratio = [0.5, 2]\n");
  const Sweep b = load(
      "[run]\nduration = 20\ncheckpoint_interval = 0.5\ncheckpoint_wall = 0\nkeep = 7\n"
      "plateau_start = 5\nplateau_end = 15\n[study]\njobs = 4\nthreads = 8\n"
      "[sweep]\ndensity_ratio = [0.5, 2]\n");
  EXPECT_EQ(keys(a), keys(b));
  EXPECT_EQ(b.run.duration, 20.0);
  EXPECT_EQ(b.run.checkpoint_interval, 0.5);
  EXPECT_EQ(b.run.checkpoint_wall, 0.0);
  EXPECT_EQ(b.run.keep, 7);
  EXPECT_EQ(b.run.plateau_start, 5.0);
  EXPECT_EQ(b.run.plateau_end, 15.0);
  EXPECT_EQ(b.jobs, 4);
  EXPECT_EQ(b.threads, 8);
  // The sample interval is recorded in the state: it is a parameter of the run.
  const Sweep c = load("[run]\nsample_interval = 0.25\n[sweep]\ndensity_ratio = [0.5, 2]\n");
  EXPECT_NE(keys(a), keys(c));
}

TEST_F(SweepFile, PlateauWindowDefaultsToTheLastThird) {
  EXPECT_EQ(load("[run]\nduration = 30\n[sweep]\ndensity_ratio = [1]\n").run.plateau_start, 20.0);
  const Sweep s = load("[run]\nduration = 30\nplateau_end = 24\n[sweep]\ndensity_ratio = [1]\n");
  EXPECT_EQ(s.run.plateau_start, 16.0);
  EXPECT_EQ(s.run.plateau_end, 24.0);
  EXPECT_EQ(load("[run]\nduration = 30\nplateau_start = 10\n[sweep]\ndensity_ratio = [1]\n").run.plateau_end, 30.0);
}

TEST_F(SweepFile, OutputIsRelativeToTheSweepFilesDirectory) {
  const Sweep s = load("[study]\nname = \"x\"\noutput = \"../out/here/\"\n[sweep]\ndensity_ratio = [1]\n");
  EXPECT_EQ(s.output_dir, (dir_.parent_path() / "out" / "here").lexically_normal());
  EXPECT_EQ(load("[study]\nname = \"abc\"\n[sweep]\ndensity_ratio = [1]\n").output_dir, dir_ / "abc-results");
  EXPECT_EQ(load("[study]\noutput = \"/tmp/abs\"\n[sweep]\ndensity_ratio = [1]\n").output_dir, fs::path("/tmp/abs"));
}

TEST_F(SweepFile, RatiosComeInAscendingOrder) {
  const Sweep s = load("[sweep]\ndensity_ratio = [2, 0.5, 1]\n");
  ASSERT_EQ(s.runs.size(), 3u);
  EXPECT_EQ(s.runs[0].density_ratio, 0.5);
  EXPECT_EQ(s.runs[1].density_ratio, 1.0);
  EXPECT_EQ(s.runs[2].density_ratio, 2.0);
  EXPECT_EQ(s.runs[2].params.scene.species[kSmall].density, 2600.0);
}

TEST_F(SweepFile, StepRangeIncludesStopAndHasNoFloatDrift) {
  const Sweep r = load("[sweep]\ndensity_ratio = { start = 0.1, stop = 0.5, step = 0.1 }\n");
  const Sweep l = load("[sweep]\ndensity_ratio = [0.1, 0.2, 0.3, 0.4, 0.5]\n");
  ASSERT_EQ(r.runs.size(), 5u);
  EXPECT_EQ(r.runs[2].density_ratio, 0.3);  // not 0.30000000000000004
  EXPECT_EQ(keys(r), keys(l));
  const Sweep wide = load("[sweep]\ndensity_ratio = { start = 0.25, stop = 3, step = 0.25 }\n");
  ASSERT_EQ(wide.runs.size(), 12u);
  EXPECT_EQ(wide.runs.back().density_ratio, 3.0);
  // A stop that no step reaches: the last value below it.
  const Sweep open = load("[sweep]\ndensity_ratio = { start = 0.5, stop = 1.9, step = 0.5 }\n");
  ASSERT_EQ(open.runs.size(), 3u);
  EXPECT_EQ(open.runs.back().density_ratio, 1.5);
}

TEST_F(SweepFile, CountRangeIncludesBothEnds) {
  const Sweep s = load("[sweep.density_ratio]\nstart = 0.5\nstop = 2\ncount = 4\n");
  ASSERT_EQ(s.runs.size(), 4u);
  EXPECT_EQ(s.runs[0].density_ratio, 0.5);
  EXPECT_EQ(s.runs[1].density_ratio, 1.0);
  EXPECT_EQ(s.runs[2].density_ratio, 1.5);
  EXPECT_EQ(s.runs[3].density_ratio, 2.0);
  const Sweep t = load("[sweep]\ndensity_ratio = { start = 0.1, stop = 0.7, count = 7 }\n");
  EXPECT_EQ(keys(t), keys(load("[sweep]\ndensity_ratio = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]\n")));
  EXPECT_EQ(load("[sweep]\ndensity_ratio = { start = 2, stop = 2, count = 1 }\n").runs.size(), 1u);
}

TEST_F(SweepFile, ReplicaRRunsSeedPlusR) {
  const Sweep s = load("[particles]\nseed = 7\n[sweep]\ndensity_ratio = [0.5, 2]\nreplicas = 3\n");
  ASSERT_EQ(s.runs.size(), 6u);
  std::set<std::string> distinct;
  for (std::size_t i = 0; i < s.runs.size(); ++i) {
    EXPECT_EQ(s.runs[i].density_ratio, i < 3 ? 0.5 : 2.0);
    EXPECT_EQ(s.runs[i].replica, static_cast<int>(i % 3));
    EXPECT_EQ(s.runs[i].params.scene.seed, 7u + i % 3);
    distinct.insert(s.runs[i].key);
  }
  EXPECT_EQ(distinct.size(), 6u);
  // Replica 0 is the run of the same sweep without replicas.
  EXPECT_EQ(s.runs[0].key, load("[particles]\nseed = 7\n[sweep]\ndensity_ratio = [0.5]\n").runs[0].key);
}

TEST_F(SweepFile, MoreReplicasAtSomeRatiosAddRunsAndKeepEveryOtherKey) {
  const std::string head = "[particles]\nseed = 7\n[sweep]\ndensity_ratio = [0.25, 0.5, 2, 3]\n";
  const Sweep plain = load(head);
  const Sweep s = load(head + "more_replicas = 2\nmore_replicas_at = [2, 0.5]\n");
  ASSERT_EQ(s.runs.size(), 8u);  // 1 + 3 + 3 + 1
  const std::vector<std::pair<double, int>> expected = {{0.25, 0}, {0.5, 0}, {0.5, 1}, {0.5, 2},
                                                        {2.0, 0},  {2.0, 1}, {2.0, 2}, {3.0, 0}};
  std::set<std::string> distinct;
  for (std::size_t i = 0; i < s.runs.size(); ++i) {
    EXPECT_EQ(s.runs[i].density_ratio, expected[i].first) << i;
    EXPECT_EQ(s.runs[i].replica, expected[i].second) << i;
    EXPECT_EQ(s.runs[i].params.scene.seed, 7u + static_cast<unsigned>(expected[i].second)) << i;
    distinct.insert(s.runs[i].key);
  }
  EXPECT_EQ(distinct.size(), 8u);
  // The runs of the sweep without them keep their keys: adding replicas to a running study
  // leaves its runs (and their results) alone.
  for (const RunSpec& r : plain.runs)
    EXPECT_TRUE(std::any_of(s.runs.begin(), s.runs.end(), [&](const RunSpec& x) { return x.key == r.key; }));
  // The same runs as replicas = 3 at those ratios alone.
  const Sweep three = load("[particles]\nseed = 7\n[sweep]\ndensity_ratio = [0.5]\nreplicas = 3\n");
  for (int r = 0; r < 3; ++r) EXPECT_EQ(s.runs[1 + r].key, three.runs[r].key);
  // With sweep.replicas: more on top of it; with an axis: at every grid point of the ratio.
  const Sweep both = load(head + "replicas = 2\nmore_replicas = 1\nmore_replicas_at = [3]\n[sweep.axes]\n"
                                 "\"drum.omega\" = [1.0, 1.5]\n");
  EXPECT_EQ(both.runs.size(), 2u * (2 + 2 + 2 + 3));
  EXPECT_EQ(std::count_if(both.runs.begin(), both.runs.end(), [](const RunSpec& r) { return r.replica == 2; }), 2);
}

TEST_F(SweepFile, ExtraAxesExpandAsAGridInCanonicalOrder) {
  const Sweep s = load(R"(
[sweep]
density_ratio = [2, 0.5]
replicas = 2
[sweep.axes]
"numerics.stiffness_scale" = [1.0, 0.5]
"drum.omega" = [1.5, 1.0]
)");
  ASSERT_EQ(s.runs.size(), 16u);
  // ratio, then drum.omega, then numerics.stiffness_scale (by key), then replica.
  std::size_t i = 0;
  for (double ratio : {0.5, 2.0})
    for (double omega : {1.0, 1.5})
      for (double scale : {0.5, 1.0})
        for (int replica : {0, 1}) {
          const RunSpec& r = s.runs[i++];
          EXPECT_EQ(r.density_ratio, ratio);
          EXPECT_EQ(r.replica, replica);
          EXPECT_EQ(r.params.drum.omega, omega);
          EXPECT_EQ(r.params.numerics.stiffness_scale, scale);
          ASSERT_EQ(r.axes.size(), 2u);
          EXPECT_EQ(r.axes[0], std::make_pair(std::string("drum.omega"), AxisValue(omega)));
          EXPECT_EQ(r.axes[1], std::make_pair(std::string("numerics.stiffness_scale"), AxisValue(scale)));
        }
}

TEST_F(SweepFile, AxesAcceptSweepFileNamesDottedKeysRangesAndIntegers) {
  const Sweep s = load(R"(
[sweep]
density_ratio = [1]
[sweep.axes]
"particles.small_diameter" = [0.0015, 0.002]
analysis.rings = { start = 4, stop = 8, step = 2 }
)");
  ASSERT_EQ(s.runs.size(), 6u);
  EXPECT_EQ(s.runs[0].axes[0].first, "observe.segregation.rings");
  EXPECT_EQ(s.runs[0].axes[1].first, "scene.small.diameter");
  EXPECT_EQ(s.runs[0].params.observe.segregation.rings, 4);
  EXPECT_EQ(s.runs[5].params.observe.segregation.rings, 8);
  EXPECT_EQ(s.runs[5].params.scene.species[kSmall].diameter, 0.002);
  // An axis value equal to the default gives the default's run.
  const Sweep d = load("[sweep]\ndensity_ratio = [1]\naxes = { \"numerics.stiffness_scale\" = [1.0] }\n");
  EXPECT_EQ(d.runs[0].key, params_hash(paper(1.0)));
}

// Names and flags are axes too (one knob at a time of an accuracy chart, examples/accuracy/):
// values sorted (names alphabetically, false before true), each run as if the value were set
// in the file.
TEST_F(SweepFile, IntegratorAndBooleanAxesExpandInCanonicalOrder) {
  const Sweep s = load(R"(
[sweep]
density_ratio = [1]
[sweep.axes]
"numerics.integrator" = ["velocity_verlet", "predictor_verlet"]
"contact.rotation" = [true, false]
contact.wall_friction = ["viscous", "spring"]
)");
  ASSERT_EQ(s.runs.size(), 8u);
  std::size_t i = 0;
  for (bool rotation : {false, true})
    for (const char* wall : {"spring", "viscous"})
      for (const char* integrator : {"predictor_verlet", "velocity_verlet"}) {
        const RunSpec& r = s.runs[i++];
        ASSERT_EQ(r.axes.size(), 3u);
        EXPECT_EQ(r.axes[0], std::make_pair(std::string("contact.rotation"), AxisValue(rotation)));
        EXPECT_EQ(r.axes[1], std::make_pair(std::string("contact.wall_friction"), AxisValue(std::string(wall))));
        EXPECT_EQ(r.axes[2], std::make_pair(std::string("numerics.integrator"), AxisValue(std::string(integrator))));
        EXPECT_EQ(r.params.contact.rotation, rotation);
        EXPECT_EQ(r.params.numerics.integrator, integrator_from_name(integrator));
        const std::string fixed = std::string("[contact]\nrotation = ") + (rotation ? "true" : "false") +
                                  "\nwall_friction = \"" + wall + "\"\n[numerics]\nintegrator = \"" + integrator +
                                  "\"\n[sweep]\ndensity_ratio = [1]\n";
        EXPECT_EQ(r.key, load(fixed).runs[0].key);
      }
}

// Every parameter of the engine can be set from a sweep file, each key lands on its own field,
// and every numeric one except densities and the seed can be an axis.
TEST_F(SweepFile, EveryEngineParameterIsReachable) {
  struct Case {
    const char* table;
    const char* key;
    const char* value;
    const char* canonical;
  };
  const Case cases[] = {
      {"drum", "radius", "0.03", "drum.radius"},
      {"drum", "length", "0.06", "drum.length"},
      {"drum", "omega", "1.25", "drum.omega"},
      {"drum", "gravity", "9.5", "drum.gravity"},
      {"particles", "small_diameter", "0.0021", "scene.small.diameter"},
      {"particles", "large_diameter", "0.0031", "scene.large.diameter"},
      {"particles", "large_density", "1000", "scene.large.density"},
      {"particles", "n_total", "1000", "scene.n_total"},
      {"particles", "n_small", "600", "scene.n_small"},
      {"particles", "n_large", "300", "scene.n_large"},
      {"particles", "fill_fraction", "0.4", "scene.fill_fraction"},
      {"particles", "solid_fraction", "0.6", "scene.solid_fraction"},
      {"particles", "seed", "5", "scene.seed"},
      {"particles", "settle_speed_fraction", "0.02", "scene.settle_speed_fraction"},
      {"particles", "settle_max_time", "4", "scene.settle_max_time"},
      {"contact", "k_n", "9000", "contact.k_n"},
      {"contact", "restitution_pp", "0.6", "contact.restitution_pp"},
      {"contact", "restitution_pw", "0.7", "contact.restitution_pw"},
      {"contact", "mu_pp", "0.4", "contact.mu_pp"},
      {"contact", "mu_pw", "0.3", "contact.mu_pw"},
      {"contact", "k_s_ratio", "0.25", "contact.k_s_ratio"},
      {"contact", "gamma_s_ratio", "0.5", "contact.gamma_s_ratio"},
      {"contact", "clip_attraction", "true", "contact.clip_attraction"},
      {"contact", "wall_friction", "\"viscous\"", "contact.wall_friction"},
      {"contact", "rotation", "false", "contact.rotation"},
      {"numerics", "dt", "1e-6", "numerics.dt"},
      {"numerics", "steps_per_contact", "30", "numerics.steps_per_contact"},
      {"numerics", "stiffness_scale", "0.5", "numerics.stiffness_scale"},
      {"numerics", "integrator", "\"predictor_verlet\"", "numerics.integrator"},
      {"numerics", "skin", "0.0003", "numerics.skin"},
      {"numerics", "allow_unstable_dt", "true", "numerics.allow_unstable_dt"},
      {"numerics", "blowup_overlap_fraction", "0.3", "numerics.blowup_overlap_fraction"},
      {"run", "sample_interval", "0.25", "observe.sample_interval"},
      {"analysis", "slice_width", "0.004", "observe.segregation.slice_width"},
      {"analysis", "rings", "5", "observe.segregation.rings"},
      {"analysis", "shuffles", "16", "observe.segregation.shuffles"},
      {"analysis", "front_margin", "2.5", "observe.front.margin"},
      {"analysis", "front_min_excess", "0.2", "observe.front.min_excess"},
      {"analysis", "min_species_count", "3", "observe.segregation.min_species_count"},
      {"analysis", "front_threshold", "0.2", "observe.front.threshold"},
      {"analysis", "penetration_fraction", "0.1", "observe.front.penetration_fraction"},
  };
  const auto defaults = canonical_map(paper(1.0));
  std::set<std::string> reached = {"scene.small.density"};  // set by the ratio
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(c.table) + "." + c.key);
    std::string text = std::string("[") + c.table;
    text += std::string("]\n") + c.key + " = " + c.value + "\n[sweep]\ndensity_ratio = [1]\n";
    const Sweep s = load(text);
    auto changed = canonical_map(s.runs[0].params);
    if (std::string(c.canonical) == "scene.large.density") changed.erase("scene.small.density");
    std::vector<std::string> diff;
    for (const auto& [k, v] : changed)
      if (defaults.at(k) != v) diff.push_back(k);
    ASSERT_EQ(diff, std::vector<std::string>{c.canonical});
    reached.insert(c.canonical);
    // Numeric parameters are axes under either name, except the densities and the seed.
    const std::string err =
        error_of("[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"" + std::string(c.canonical) + "\" = [1]\n");
    EXPECT_EQ(err.find("unknown axis"), std::string::npos) << err;
  }
  std::set<std::string> all;
  for (const auto& [k, v] : defaults) all.insert(k);
  EXPECT_EQ(reached, all) << "a parameter of engine/param_table.cpp has no sweep-file key";
}

TEST_F(SweepFile, DocumentationListsEveryKey) {
  std::ifstream in(kRepo / "docs" / "sweep-files.md");
  std::stringstream doc;
  doc << in.rdbuf();
  ASSERT_FALSE(doc.str().empty());
  for (const std::string& key : sweep_file_keys()) {
    const std::string table = key.substr(0, key.find('.')), leaf = key.substr(key.find('.') + 1);
    EXPECT_NE(doc.str().find("## [" + table + "]"), std::string::npos) << table;
    EXPECT_NE(doc.str().find("| `" + leaf + "`"), std::string::npos) << key;
  }
}

// The key, default, unit and allowed cells of every run parameter's row are those the engine's
// parameter table gives (parameter_doc_rows), and every row of the parameter sections is a
// parameter's. On a difference the message shows the row to write.
TEST_F(SweepFile, DocumentationRowsMatchTheParameterTable) {
  std::ifstream in(kRepo / "docs" / "sweep-files.md");
  std::map<std::string, std::map<std::string, std::string>> rows;  // "## [table]" -> key -> line
  std::string section;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("## ", 0) == 0)
      section = line.rfind("## [", 0) == 0 ? line.substr(4, line.find(']') - 4) : "";
    else if (!section.empty() && line.rfind("| `", 0) == 0)
      rows[section][line.substr(3, line.find('`', 3) - 3)] = line;
  }
  ASSERT_FALSE(rows.empty());
  std::set<std::pair<std::string, std::string>> generated;
  for (const ParameterDocRow& r : parameter_doc_rows()) {
    SCOPED_TRACE(r.table + "." + r.key);
    generated.emplace(r.table, r.key);
    const auto row = rows[r.table].find(r.key);
    ASSERT_TRUE(row != rows[r.table].end()) << "no row in ## [" << r.table << "]; the table gives\n" << r.cells;
    EXPECT_EQ(row->second.substr(0, r.cells.size() + 1), r.cells + " ") << "the table gives\n" << r.cells;
  }
  EXPECT_EQ(generated.size(), 41u);  // every parameter but the small density and the threads
  for (const char* table : {"drum", "particles", "contact", "numerics", "analysis"})
    for (const auto& [key, line] : rows[table])
      EXPECT_TRUE(generated.count({table, key})) << line << "\n: not a parameter of the table";
}

// ---------------------------------------------------------------------------------------------
// Bad input: each a SweepError whose message starts with the file's path, names the key (with
// line:column where a place in the file is to blame) and says what is allowed.

struct BadCase {
  const char* name;
  const char* text;
  std::vector<std::string> expected;  // substrings of the message after "<path>"
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class BadSweep : public SweepFile, public ::testing::WithParamInterface<BadCase> {};

TEST_P(BadSweep, IsRefusedWithAClearMessage) {
  const BadCase& c = GetParam();
  const fs::path file = write("bad.toml", c.text);
  try {
    load_sweep(file);
    FAIL() << "loaded without error";
  } catch (const SweepError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(file.string(), 0), 0u) << msg;
    for (const std::string& part : c.expected)
      EXPECT_NE(msg.find(part), std::string::npos) << "missing \"" << part << "\" in\n" << msg;
  }
}

const char* const kOk = "\n[sweep]\ndensity_ratio = [0.5, 2]\n";

// clang-format off
INSTANTIATE_TEST_SUITE_P(Corpus, BadSweep, ::testing::Values(
  BadCase{"misspelled_key", "[drum]\nraduis = 0.02\n[sweep]\ndensity_ratio = [1]\n",
          {":2:1: unknown key drum.raduis; did you mean drum.radius?", "keys of [drum]: radius, length, omega, gravity"}},
  BadCase{"key_in_the_wrong_table", "[drum]\nseed = 3\n[sweep]\ndensity_ratio = [1]\n",
          {":2:1: unknown key drum.seed; did you mean particles.seed?"}},
  BadCase{"misspelled_table", "[drums]\nradius = 0.02\n[sweep]\ndensity_ratio = [1]\n",
          {":1:2: unknown table [drums]; did you mean [drum]?", "allowed tables: [study], [drum]"}},
  BadCase{"top_level_key", "radius = 0.02\n[sweep]\ndensity_ratio = [1]\n",
          {":1:1: unknown top-level key radius; did you mean drum.radius?"}},
  BadCase{"small_density_is_the_ratio", "[particles]\nsmall_density = 650\n[sweep]\ndensity_ratio = [1]\n",
          {":2:1: unknown key particles.small_density", "sweep.density_ratio * particles.large_density"}},
  BadCase{"string_for_a_number", "[drum]\nradius = \"big\"\n[sweep]\ndensity_ratio = [1]\n",
          {":2:10: drum.radius = \"big\": wrong type (a string); allowed: a number > 0 [m]"}},
  BadCase{"float_for_an_integer", "[analysis]\nrings = 6.5\n[sweep]\ndensity_ratio = [1]\n",
          {":2:9: analysis.rings = 6.5: wrong type (a float); allowed: an integer in [1, 1000]"}},
  BadCase{"nan_radius", "[drum]\nradius = nan\n[sweep]\ndensity_ratio = [1]\n",
          {":2:10: drum.radius = nan: not a finite number; allowed: a number > 0 [m]"}},
  BadCase{"zero_radius", "[drum]\nradius = 0\n[sweep]\ndensity_ratio = [1]\n",
          {":2:10: drum.radius = 0: must be > 0 [m]"}},
  BadCase{"negative_length", "[drum]\nlength = -0.07\n[sweep]\ndensity_ratio = [1]\n",
          {":2:10: drum.length = -0.07: must be > 0 [m]"}},
  BadCase{"negative_diameter", "[particles]\nsmall_diameter = -0.002\n[sweep]\ndensity_ratio = [1]\n",
          {":2:18: particles.small_diameter = -0.002: must be > 0 [m]"}},
  BadCase{"zero_density", "[particles]\nlarge_density = 0\n[sweep]\ndensity_ratio = [1]\n",
          {":2:17: particles.large_density = 0: must be > 0 [kg/m^3]"}},
  BadCase{"default_particles_too_large_for_the_drum", "[drum]\nradius = 0.0025\n[sweep]\ndensity_ratio = [1]\n",
          {": particles.large_diameter = 0.003 (the default): must be smaller than drum.radius"}},
  BadCase{"zero_duration", "[run]\nduration = 0\n[sweep]\ndensity_ratio = [1]\n",
          {":2:12: run.duration = 0: out of range; allowed: a number > 0 [s]"}},
  BadCase{"negative_sample_interval", "[run]\nsample_interval = -1\n[sweep]\ndensity_ratio = [1]\n",
          {":2:19: run.sample_interval = -1: must be > 0 [s]"}},
  BadCase{"plateau_beyond_duration", "[run]\nduration = 10\nplateau_end = 20\n[sweep]\ndensity_ratio = [1]\n",
          {":3:15: run.plateau_end = 20: out of range; allowed: a number in (0, run.duration = 10] [s]"}},
  BadCase{"restitution_above_one", "[contact]\nrestitution_pp = 1.5\n[sweep]\ndensity_ratio = [1]\n",
          {":2:18: contact.restitution_pp = 1.5: must be in (0, 1]"}},
  BadCase{"negative_ratio", "[sweep]\ndensity_ratio = [0.5, -2]\n",
          {":2:23: sweep.density_ratio: the value -2 is out of range; allowed: numbers > 0"}},
  BadCase{"zero_ratio", "[sweep]\ndensity_ratio = [0]\n",
          {":2:18: sweep.density_ratio: the value 0 is out of range; allowed: numbers > 0"}},
  BadCase{"duplicate_ratio", "[sweep]\ndensity_ratio = [0.5, 2, 5e-1]\n",
          {"sweep.density_ratio: the value 0.5 appears twice; allowed: each value once"}},
  BadCase{"string_ratio", "[sweep]\ndensity_ratio = [\"half\"]\n",
          {":2:18: sweep.density_ratio[0] = \"half\": wrong type (a string); allowed: a list of numbers"}},
  BadCase{"empty_ratio_list", "[sweep]\ndensity_ratio = []\n",
          {":2:17: sweep.density_ratio = []: empty list; allowed: a list of numbers"}},
  BadCase{"no_sweep_at_all", "[drum]\nradius = 0.02\n",
          {": empty sweep: no density ratios ([sweep] density_ratio is missing); allowed: a list of numbers > 0"}},
  BadCase{"empty_file", "", {": empty sweep: no density ratios"}},
  BadCase{"range_with_zero_step", "[sweep]\ndensity_ratio = { start = 0.5, stop = 2, step = 0 }\n",
          {":2:17: sweep.density_ratio = { start = 0.5, stop = 2, step = 0 }: step must be > 0"}},
  BadCase{"range_backwards", "[sweep]\ndensity_ratio = { start = 2, stop = 0.5, step = 0.5 }\n",
          {"stop < start; allowed: stop >= start"}},
  BadCase{"range_misspelled_key", "[sweep]\ndensity_ratio = { start = 0.5, stop = 2, stpe = 0.5 }\n",
          {":2:42: unknown key sweep.density_ratio.stpe; did you mean sweep.density_ratio.step?"}},
  BadCase{"range_with_step_and_count", "[sweep]\ndensity_ratio = { start = 0.5, stop = 2, step = 0.5, count = 4 }\n",
          {"incomplete range; allowed: { start = , stop = , step = } with step > 0, or { start = , stop = , count = }"}},
  BadCase{"zero_replicas", "[sweep]\ndensity_ratio = [1]\nreplicas = 0\n",
          {":3:12: sweep.replicas = 0: out of range; allowed: an integer in [1, 10000]"}},
  BadCase{"more_replicas_alone", "[sweep]\ndensity_ratio = [1, 2]\nmore_replicas = 1\n",
          {":3:17: sweep.more_replicas is set but sweep.more_replicas_at is not; allowed: both"}},
  BadCase{"more_replicas_at_alone", "[sweep]\ndensity_ratio = [1, 2]\nmore_replicas_at = [2]\n",
          {":3:20: sweep.more_replicas_at is set but sweep.more_replicas is not; allowed: both"}},
  BadCase{"more_replicas_at_unknown_ratio", "[sweep]\ndensity_ratio = [1, 2]\nmore_replicas = 1\nmore_replicas_at = [0.5]\n",
          {":4:20: sweep.more_replicas_at: 0.5 is not a density ratio of this sweep; allowed: 1, 2"}},
  BadCase{"more_replicas_at_twice", "[sweep]\ndensity_ratio = [1, 2]\nmore_replicas = 1\nmore_replicas_at = [2, 2.0]\n",
          {":4:20: sweep.more_replicas_at: 2 appears twice; allowed: each ratio once"}},
  BadCase{"more_replicas_at_empty", "[sweep]\ndensity_ratio = [1, 2]\nmore_replicas = 1\nmore_replicas_at = []\n",
          {":4:20: sweep.more_replicas_at = []: empty; allowed: a list of density ratios of this sweep"}},
  BadCase{"more_replicas_zero", "[sweep]\ndensity_ratio = [1, 2]\nmore_replicas = 0\nmore_replicas_at = [2]\n",
          {":3:17: sweep.more_replicas = 0: out of range; allowed: an integer in [1, 9999]"}},
  BadCase{"more_replicas_beyond_the_limit",
          "[sweep]\ndensity_ratio = [1, 2]\nreplicas = 9000\nmore_replicas = 1001\nmore_replicas_at = [2]\n",
          {":4:17: sweep.more_replicas = 1001: out of range; allowed: an integer in [1, 1000] (10000 - sweep.replicas = 9000)"}},
  BadCase{"more_replicas_not_an_integer", "[sweep]\ndensity_ratio = [1, 2]\nmore_replicas = 1.5\nmore_replicas_at = [2]\n",
          {":3:17: sweep.more_replicas = 1.5: wrong type (a float); allowed: an integer in [1, 10000 - sweep.replicas]"}},
  BadCase{"bad_integrator", "[numerics]\nintegrator = \"rk4\"\n[sweep]\ndensity_ratio = [1]\n",
          {":2:14: numerics.integrator = \"rk4\": unknown integrator; allowed: \"velocity_verlet\" or \"predictor_verlet\""}},
  BadCase{"retired_integrator", "[numerics]\nintegrator = \"symplectic_euler\"\n[sweep]\ndensity_ratio = [1]\n",
          {":2:14: numerics.integrator = \"symplectic_euler\": retired: it produced velocity Verlet's trajectory under "
           "another name (the leapfrog identity, docs/physics.md); allowed: \"velocity_verlet\" or \"predictor_verlet\""}},
  BadCase{"bad_wall_friction", "[contact]\nwall_friction = \"sticky\"\n[sweep]\ndensity_ratio = [1]\n",
          {":2:17: contact.wall_friction = \"sticky\": unknown wall friction law; allowed: \"spring\" or \"viscous\""}},
  BadCase{"rotation_not_a_boolean", "[contact]\nrotation = 0\n[sweep]\ndensity_ratio = [1]\n",
          {":2:12: contact.rotation = 0: wrong type (an integer); allowed: true or false"}},
  BadCase{"unstable_time_step", "[numerics]\ndt = 1e-3\n[sweep]\ndensity_ratio = [1]\n",
          {":2:6: numerics.dt = 0.001 s violates the", "allowed: dt < ", "numerics.allow_unstable_dt = true"}},
  BadCase{"axis_over_unknown_key", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"numerics.stiffnes_scale\" = [0.5, 1]\n",
          {":4:1: unknown axis sweep.axes.\"numerics.stiffnes_scale\"; did you mean \"numerics.stiffness_scale\"?",
           "allowed: a parameter of a run"}},
  BadCase{"axis_over_density", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"particles.large_density\" = [1000, 2000]\n",
          {":4:1: axis sweep.axes.\"particles.large_density\": densities are swept by sweep.density_ratio"}},
  BadCase{"axis_over_seed", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"scene.seed\" = [1, 2]\n",
          {":4:1: axis sweep.axes.\"scene.seed\": seeds are swept by sweep.replicas"}},
  BadCase{"axis_of_names_given_numbers", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"numerics.integrator\" = [1, 2]\n",
          {":4:26: sweep.axes.\"numerics.integrator\"[0] = 1: wrong type (an integer); allowed: a list of names, each "
           "\"velocity_verlet\" or \"predictor_verlet\""}},
  BadCase{"axis_of_an_unknown_integrator", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"numerics.integrator\" = [\"velocity_verlet\", \"rk4\"]\n",
          {":4:45: sweep.axes.\"numerics.integrator\"[1] = \"rk4\": unknown integrator; allowed: a list of names"}},
  BadCase{"axis_of_a_retired_integrator", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"numerics.integrator\" = [\"symplectic_euler\"]\n",
          {":4:26: sweep.axes.\"numerics.integrator\"[0] = \"symplectic_euler\": retired"}},
  BadCase{"axis_of_flags_given_a_number", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"contact.rotation\" = [true, 0]\n",
          {":4:29: sweep.axes.\"contact.rotation\"[1] = 0: wrong type (an integer); allowed: a list of booleans, e.g. [false, true]"}},
  BadCase{"axis_of_flags_twice_the_same", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"contact.clip_attraction\" = [true, true]\n",
          {":4:36: sweep.axes.\"contact.clip_attraction\": the value true appears twice; allowed: each value once"}},
  BadCase{"axis_of_flags_as_a_range", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"contact.rotation\" = { start = 0, stop = 1, step = 1 }\n",
          {":4:22: sweep.axes.\"contact.rotation\" = { start = 0, stop = 1, step = 1 }: a range takes numbers; allowed: "
           "a list of booleans"}},
  BadCase{"axis_over_the_stability_guard", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"numerics.allow_unstable_dt\" = [false, true]\n",
          {":4:1: axis sweep.axes.\"numerics.allow_unstable_dt\": the stability guard is not a model knob"}},
  BadCase{"axis_over_a_setting", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"run.duration\" = [1, 2]\n",
          {":4:1: axis sweep.axes.\"run.duration\": run.duration is a setting shared by every run"}},
  BadCase{"axis_and_fixed_value", "[numerics]\nstiffness_scale = 0.5\n[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"numerics.stiffness_scale\" = [0.5, 1]\n",
          {":6:1: axis sweep.axes.\"numerics.stiffness_scale\": numerics.stiffness_scale is also set (at line 2)"}},
  BadCase{"axis_value_out_of_range", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"numerics.stiffness_scale\" = [0.5, -1]\n",
          {":4:1: numerics.stiffness_scale = -1: must be > 0 (in the runs with numerics.stiffness_scale = -1)"}},
  BadCase{"table_as_a_value", "drum = 3\n[sweep]\ndensity_ratio = [1]\n",
          {":1:8: drum = 3: wrong type (an integer); allowed: a table [drum]"}},
  BadCase{"not_toml", "this is { not toml\n", {":1:6: not valid TOML", "expected a TOML sweep file"}},
  // toml++ locates an unclosed array or inline table where it gives up (the next table header):
  // the message also names the key and the line where the value began.
  BadCase{"unclosed_array", "[study]\nname = \"x\"\n\n[sweep]\ndensity_ratio = [0.5, # comment ]\n  2.0\n\n[run]\nduration = 1.0\n",
          {":8:1: not valid TOML", "(the value of density_ratio, which begins at line 5, is not closed)"}},
  // (An inline table cannot span lines in TOML, so toml++ already reports it on its own line.)
  BadCase{"unclosed_axis_list", "[sweep]\ndensity_ratio = [1]\n[sweep.axes]\n\"numerics.integrator\" = [\"velocity_verlet\",\n  \"predictor_verlet]\"\n[run]\nduration = 1.0\n",
          {":6:", "not valid TOML", "(the value of \"numerics.integrator\", which begins at line 4, is not closed)"}},
  BadCase{"json_instead_of_toml", "{\"sweep\": {\"density_ratio\": [1]}}\n", {":1:1: not valid TOML"}},
  BadCase{"binary_garbage", "\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", {":1:", "not valid TOML"}},
  BadCase{"duplicate_key", "[drum]\nradius = 0.02\nradius = 0.03\n[sweep]\ndensity_ratio = [1]\n",
          {":3:", "not valid TOML", "cannot redefine existing floating-point 'radius'"}},
  BadCase{"empty_name", "[study]\nname = \"\"\n[sweep]\ndensity_ratio = [1]\n",
          {":2:8: study.name = \"\": not a usable name; allowed: a non-empty name without '/'"}},
  BadCase{"zero_jobs", "[study]\njobs = 0\n[sweep]\ndensity_ratio = [1]\n",
          {":2:8: study.jobs = 0: out of range; allowed: an integer in [1, 1024]"}}),
  [](const ::testing::TestParamInfo<BadCase>& info) { return std::string(info.param.name); });
// clang-format on

TEST_F(SweepFile, SeveralErrorsAreReportedTogetherInFileOrder) {
  const std::string msg = error_of("[drum]\nraduis = 1\n[contact]\nmu_p = 0.5\nk_n = \"soft\"\n" + std::string(kOk));
  const std::string path = (dir_ / "bad.toml").string();
  const std::size_t a = msg.find(path + ":2:1: unknown key drum.raduis");
  const std::size_t b = msg.find(path + ":4:1: unknown key contact.mu_p; did you mean contact.mu_pp?");
  const std::size_t c = msg.find(path + ":5:7: contact.k_n = \"soft\": wrong type");
  ASSERT_NE(a, std::string::npos) << msg;
  ASSERT_NE(b, std::string::npos) << msg;
  ASSERT_NE(c, std::string::npos) << msg;
  EXPECT_LT(a, b);
  EXPECT_LT(b, c);
}

TEST_F(SweepFile, MissingFileIsRefused) {
  const fs::path file = dir_ / "nope.toml";
  try {
    load_sweep(file);
    FAIL();
  } catch (const SweepError& e) {
    EXPECT_EQ(std::string(e.what()), file.string() +
                                         ": cannot read the sweep file: no such file; expected a TOML sweep "
                                         "file (docs/sweep-files.md)");
  }
}

TEST_F(SweepFile, DirectoryIsRefused) {
  try {
    load_sweep(dir_);
    FAIL();
  } catch (const SweepError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(dir_.string() + ": is a directory, not a sweep file", 0), 0u) << e.what();
  }
}

TEST_F(SweepFile, UnreadableFileIsRefused) {
  const fs::path file = write("locked.toml", kOk);
  fs::permissions(file, fs::perms::none);
  const auto load = [&]() -> std::string {
    try {
      load_sweep(file);
      return "loaded";
    } catch (const SweepError& e) {
      return e.what();
    }
  };
  std::string said;
  if (::geteuid() != 0) {
    said = load();
  } else {
    // Root reads any file (CI runs as root): the load runs in a child that gives up root for
    // nobody (uid and gid 65534) and sends back what it was told.
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(3);
      const std::string m = load();
      const bool sent = ::write(fds[1], m.data(), m.size()) == static_cast<ssize_t>(m.size());
      ::_exit(sent ? 0 : 4);
    }
    ::close(fds[1]);
    char buf[4096];
    for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) said.append(buf, static_cast<std::size_t>(n));
    ::close(fds[0]);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the unprivileged child failed: " << status;
  }
  EXPECT_EQ(said.rfind(file.string() + ": cannot read the sweep file: Permission denied", 0), 0u) << said;
}

TEST_F(SweepFile, PathThroughAFileIsRefused) {
  const fs::path file = write("plain", kOk) / "s.toml";
  try {
    load_sweep(file);
    FAIL();
  } catch (const SweepError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(file.string() + ": cannot read the sweep file: ", 0), 0u) << e.what();
  }
}

TEST_F(SweepFile, DeviceIsRefused) {
  try {
    load_sweep("/dev/null");
    FAIL();
  } catch (const SweepError& e) {
    EXPECT_EQ(std::string(e.what()), "/dev/null: is not a regular file; expected a TOML sweep file (docs/sweep-files.md)");
  }
}

TEST_F(SweepFile, LoadingWritesNothing) {
  write("s.toml", kOk);
  load_sweep(dir_ / "s.toml");
  EXPECT_FALSE(fs::exists(dir_ / "s-results"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

// The speed-accuracy chart (examples/accuracy/, docs/speed-accuracy.md): one knob at a time
// against the reference. Every run of every file equals the reference run of its ratio and
// replica except in its file's knobs, and no two files compute the same run (separate output
// directories would run it twice).
TEST_F(SweepFile, AccuracyChartFilesVaryOneKnobEachAroundTheReference) {
  const fs::path dir = kRepo / "examples" / "accuracy";
  const Sweep reference = load_sweep(dir / "reference.toml");
  ASSERT_EQ(reference.runs.size(), 6u);  // ratios 0.5 and 2, 3 replicas
  const std::map<std::string, std::set<std::string>> knobs = {
      // The reference is predictor Verlet at N = 30; the graded settings are velocity Verlet
      // (the default integrator) unless their knob is the integrator.
      {"steps-per-contact.toml", {"numerics.steps_per_contact", "numerics.integrator"}},
      {"stiffness.toml", {"numerics.steps_per_contact", "numerics.stiffness_scale", "numerics.integrator"}},
      {"integrator.toml", {"numerics.steps_per_contact"}},
      {"wall-friction.toml", {"numerics.steps_per_contact", "numerics.integrator", "contact.wall_friction"}},
      {"rotation.toml", {"numerics.steps_per_contact", "numerics.integrator", "contact.rotation"}},
      {"clip-attraction.toml", {"numerics.steps_per_contact", "numerics.integrator", "contact.clip_attraction"}},
      // More replicas of the reference itself: other placement seeds, nothing else.
      {"reference-replicas.toml", {"scene.seed"}},
  };
  std::set<std::string> keys;
  for (const RunSpec& r : reference.runs) keys.insert(r.key);
  std::size_t files = 1;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".toml" || entry.path().filename() == "reference.toml") continue;
    SCOPED_TRACE(entry.path().filename().string());
    if (entry.path().filename() == "paper-scene.toml") {
      // The confirmation on the paper's scene: its own reference (N = 20) beside the chosen
      // N = 10, every other parameter the paper's (the fig2 example's).
      const Sweep s = load_sweep(entry.path());
      ASSERT_EQ(s.runs.size(), 8u);  // 2 ratios x 2 N x 2 replicas
      for (const RunSpec& r : s.runs) {
        SimulationParams expected = paper(r.density_ratio);
        expected.scene.seed = r.params.scene.seed;
        expected.numerics.steps_per_contact = r.params.numerics.steps_per_contact;
        expected.observe.sample_interval = r.params.observe.sample_interval;
        EXPECT_EQ(canonical_text(r.params), canonical_text(expected));
        EXPECT_TRUE(r.params.numerics.steps_per_contact == 10 || r.params.numerics.steps_per_contact == 20);
      }
      continue;
    }
    ++files;
    ASSERT_TRUE(knobs.count(entry.path().filename().string())) << "a chart file without its knobs listed here";
    const std::set<std::string>& allowed = knobs.at(entry.path().filename().string());
    const Sweep s = load_sweep(entry.path());
    ASSERT_FALSE(s.runs.empty());
    for (const RunSpec& r : s.runs) {
      EXPECT_TRUE(keys.insert(r.key).second) << "run " << r.key << " is in two chart files";
      const RunSpec* ref = nullptr;
      for (const RunSpec& q : reference.runs)
        if (q.density_ratio == r.density_ratio && q.replica == r.replica) ref = &q;
      ASSERT_NE(ref, nullptr);
      const auto a = canonical_map(r.params), b = canonical_map(ref->params);
      for (const auto& [k, v] : a) {
        if (b.at(k) != v) {
          EXPECT_TRUE(allowed.count(k)) << k << " = " << v << " differs from the reference";
        }
      }
    }
  }
  EXPECT_EQ(files, knobs.size() + 1);
}

TEST_F(SweepFile, ASyntaxErrorAfterClosedValuesNamesNoEarlierLine) {
  // The note on an unclosed value appears only where one is open: not for a repeated key after
  // closed arrays and tables, nor for a bracket inside a string or a comment.
  const fs::path file = write("bad.toml", "[sweep]\ndensity_ratio = [0.5, \"]\", 2] # [\n[drum]\nradius = 0.02\nradius = 0.03\n");
  try {
    load_sweep(file);
    FAIL() << "loaded without error";
  } catch (const SweepError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(":5:"), std::string::npos) << msg;
    EXPECT_EQ(msg.find("is not closed"), std::string::npos) << msg;
  }
}
