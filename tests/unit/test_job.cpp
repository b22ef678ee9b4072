// One job description for the manager and the worker command line; the sweep file's snapshot
// settings; scenes that cannot be placed refused when the sweep is loaded.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "job.h"
#include "sweep.h"

using namespace segwave;
namespace fs = std::filesystem;
namespace po = boost::program_options;

namespace {

// What `study worker` makes of a command line (after "worker").
JobSpec parse_worker(const std::vector<std::string>& args) {
  JobSpec job;
  std::string dir;
  po::options_description desc;
  add_worker_options(desc, job, dir);
  po::positional_options_description pos;
  pos.add("run-dir", 1);
  po::variables_map vm;
  po::store(po::command_line_parser(args).options(desc).positional(pos).run(), vm);
  po::notify(vm);
  job.run_dir = dir;
  return job;
}

void expect_same(const JobSpec& a, const JobSpec& b) {
  EXPECT_EQ(a.run_dir, b.run_dir);
  EXPECT_EQ(a.settings.duration, b.settings.duration);
  EXPECT_EQ(a.settings.checkpoint_interval, b.settings.checkpoint_interval);
  EXPECT_EQ(a.settings.checkpoint_wall, b.settings.checkpoint_wall);
  EXPECT_EQ(a.settings.keep, b.settings.keep);
  EXPECT_EQ(a.settings.snapshot_interval, b.settings.snapshot_interval);
  EXPECT_EQ(a.settings.snapshot_times, b.settings.snapshot_times);
  EXPECT_EQ(a.threads, b.threads);
  EXPECT_EQ(a.allow_version_change, b.allow_version_change);
}

class JobSweep : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("segwave-job-" + std::to_string(getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  Sweep load(const std::string& text) {
    std::ofstream(dir_ / "s.toml") << text;
    return load_sweep(dir_ / "s.toml");
  }
  std::string error_of(const std::string& text) {
    try {
      load(text);
    } catch (const SweepError& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

constexpr const char* kTinyDrum = "[drum]\nradius = 0.010\nlength = 0.020\n[particles]\nn_total = 0\n";

}  // namespace

TEST(Job, TheManagersCommandLineParsesBackToTheSameJob) {
  JobSpec job;
  job.run_dir = "/data/study/runs/0123456789abcdef";
  job.settings.duration = 0.1 + 0.2;  // not exactly 0.3: the 17 digits must carry it
  job.settings.checkpoint_interval = 1.0 / 3.0;
  job.settings.checkpoint_wall = 0;
  job.settings.keep = 7;
  job.settings.snapshot_interval = 0.25;
  job.settings.snapshot_times = {1.3, 10.3, 30.5};
  job.threads = 2;
  job.allow_version_change = true;
  std::vector<std::string> args = worker_arguments(job);
  ASSERT_EQ(args.front(), "worker");
  args.erase(args.begin());
  expect_same(parse_worker(args), job);
}

TEST(Job, TheWorkersDefaultsAreTheSweepFilesDefaults) {
  // A worker started without options runs as a run of a sweep file that sets nothing.
  const JobSpec parsed = parse_worker({"/some/run"});
  RunSettings sweep_defaults;
  JobSpec from_sweep;
  from_sweep.run_dir = "/some/run";
  from_sweep.settings = sweep_defaults;
  expect_same(parsed, from_sweep);
  EXPECT_EQ(parsed.settings.duration, 60.0);
}

TEST(Job, BadSnapshotTimesAreRefusedNamingTheValue) {
  EXPECT_THROW(parse_times("1.3,,2"), std::invalid_argument);
  EXPECT_THROW(parse_times("1.3,-2"), std::invalid_argument);
  EXPECT_THROW(parse_times("nan"), std::invalid_argument);
  try {
    parse_times("1.3,abc");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("\"abc\""), std::string::npos) << e.what();
  }
  EXPECT_EQ(parse_times("30.5,1.3,10.3,1.3"), (std::vector<double>{1.3, 10.3, 30.5}));
  JobSpec job;
  job.settings.duration = 10;
  job.settings.snapshot_times = {1.3, 10.3};
  EXPECT_THROW(check_job(job), std::invalid_argument);
}

TEST_F(JobSweep, SnapshotTimesGoToTheRunsOfTheChosenRatiosOnly) {
  const Sweep s = load(std::string(kTinyDrum) +
                       "[run]\nduration = 40\nsnapshot_times = [30.5, 1.3, 10.3]\nsnapshot_ratios = [0.5]\n"
                       "[sweep]\ndensity_ratio = [0.5, 2]\n");
  ASSERT_EQ(s.runs.size(), 2u);
  const JobSpec small = job_of(s, 0, 1, false), large = job_of(s, 1, 1, false);
  EXPECT_EQ(s.runs[0].density_ratio, 0.5);
  EXPECT_EQ(small.settings.snapshot_times, (std::vector<double>{1.3, 10.3, 30.5}));
  EXPECT_TRUE(large.settings.snapshot_times.empty());
  EXPECT_EQ(small.run_dir, s.output_dir / "runs" / s.runs[0].key);
  // Not part of the run key.
  const Sweep plain = load(std::string(kTinyDrum) + "[run]\nduration = 40\n[sweep]\ndensity_ratio = [0.5, 2]\n");
  EXPECT_EQ(plain.runs[0].key, s.runs[0].key);
  // Without snapshot_ratios: every run.
  const Sweep all = load(std::string(kTinyDrum) +
                         "[run]\nduration = 40\nsnapshot_times = [1.3]\n[sweep]\ndensity_ratio = [0.5, 2]\n");
  EXPECT_EQ(job_of(all, 1, 1, false).settings.snapshot_times, std::vector<double>{1.3});
}

TEST_F(JobSweep, BadSnapshotSettingsAreRefusedWhenTheSweepIsLoaded) {
  const std::string head = std::string(kTinyDrum) + "[run]\nduration = 40\n";
  const std::string tail = "[sweep]\ndensity_ratio = [0.5, 2]\n";
  EXPECT_NE(error_of(head + "snapshot_times = [1.3, 41]\n" + tail).find("run.snapshot_times: 41 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of(head + "snapshot_times = [1.3, \"x\"]\n" + tail).find("run.snapshot_times[1]"),
            std::string::npos);
  EXPECT_NE(error_of(head + "snapshot_times = 1.3\n" + tail).find("wrong type"), std::string::npos);
  EXPECT_NE(error_of(head + "snapshot_times = [1.3]\nsnapshot_ratios = [0.7]\n" + tail)
                .find("run.snapshot_ratios: 0.7 is not a density ratio of this sweep; allowed: 0.5, 2"),
            std::string::npos);
  EXPECT_NE(error_of(head + "snapshot_ratios = [0.5]\n" + tail).find("no snapshots are"), std::string::npos);
  EXPECT_NE(error_of(head + "snapshot_interval = -1\n" + tail).find("run.snapshot_interval = -1"), std::string::npos);
}

TEST_F(JobSweep, CountsThatCannotFitTheDrumAreRefusedWhenTheSweepIsLoaded) {
  const std::string e = error_of(
      "[drum]\nradius = 0.010\nlength = 0.020\n[particles]\nn_total = 20000\n[sweep]\ndensity_ratio = [0.5, 2]\n");
  EXPECT_NE(e.find("s.toml:5:11: particles.n_total = 20000: 15429 small particles"), std::string::npos) << e;
  EXPECT_NE(e.find("do not fit into their half of the drum (at most"), std::string::npos) << e;
  // The same counts in the paper's drum are fine.
  EXPECT_EQ(error_of("[particles]\nn_total = 20000\n[sweep]\ndensity_ratio = [0.5, 2]\n"), "");
}
