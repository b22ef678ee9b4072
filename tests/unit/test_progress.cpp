// progress.txt: one writer, one parser that never throws, whatever the file holds.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "progress.h"
#include "run_dir.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

Progress sample() {
  Progress p;
  p.phase = Phase::running;
  p.step = 123456;
  p.total_steps = 999999;
  p.time = 1.25;
  p.duration = 60;
  p.particle_steps_per_s = 2.5e7;
  p.eta_s = 4321.5;
  p.samples = 7;
  p.pid = 4242;
  p.host = "node17";
  p.updated = 1.7e9;
  p.slurm_task = "812_3";
  return p;
}

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("segwave-progress-" + name + "-" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(Progress, WrittenFileReadsBackField) {
  const fs::path d = temp_dir("roundtrip");
  Progress p = sample();
  p.phase = Phase::settling;
  p.settle_time = 0.31;
  p.settle_value = 3.5e-9;
  p.settle_threshold = 1.2e-10;
  write_progress(d, p);
  std::string error;
  const auto q = read_progress(d, &error);
  ASSERT_TRUE(q) << error;
  EXPECT_EQ(q->phase, Phase::settling);
  EXPECT_EQ(q->step, p.step);
  EXPECT_EQ(q->total_steps, p.total_steps);
  EXPECT_EQ(q->time, p.time);
  EXPECT_EQ(q->particle_steps_per_s, p.particle_steps_per_s);
  EXPECT_EQ(q->eta_s, p.eta_s);
  EXPECT_EQ(q->samples, p.samples);
  EXPECT_EQ(q->settle_time, p.settle_time);
  EXPECT_EQ(q->settle_value, p.settle_value);
  EXPECT_EQ(q->settle_threshold, p.settle_threshold);
  EXPECT_EQ(q->pid, p.pid);
  EXPECT_EQ(q->host, p.host);
  EXPECT_EQ(q->updated, p.updated);
  EXPECT_EQ(q->slurm_task, p.slurm_task);
  // No temporary file is left beside it.
  int files = 0;
  for (const auto& e : fs::directory_iterator(d)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  fs::remove_all(d);
}

TEST(Progress, UnknownValuesAreLeftOutAndReadBackAsUnknown) {
  Progress p;  // placing: no speed, ETA or settling numbers yet
  const auto q = parse_progress(format_progress(p));
  ASSERT_TRUE(q);
  EXPECT_EQ(q->phase, Phase::placing);
  EXPECT_TRUE(std::isnan(q->particle_steps_per_s));
  EXPECT_TRUE(std::isnan(q->eta_s));
  EXPECT_TRUE(std::isnan(q->settle_time));
}

TEST(Progress, UnknownKeysOfANewerWorkerAreIgnored) {
  const auto q = parse_progress(format_progress(sample()) + "gpu_temperature = 71\n");
  ASSERT_TRUE(q);
  EXPECT_EQ(q->step, 123456);
}

TEST(Progress, HostileTextsGiveAnErrorWithTheLineAndNeverThrow) {
  const std::string good = format_progress(sample());
  const std::vector<std::pair<std::string, std::string>> corpus = {
      {"", "no status line"},
      {"\n\n\n", "no status line"},
      {"status = running", ""},  // no newline at the end: still a file
      {"status running\n", "line 1: not a \"key = value\" line"},
      {"status = sleeping\n", "line 1: status = \"sleeping\": not a valid value"},
      {"status = running\ntime = nan\n", "line 2: time"},
      {"status = running\ntime = inf\n", "line 2: time"},
      {"status = running\ntime = 1e999\n", "line 2: time"},
      {"status = running\ntime = 1.5x\n", "line 2: time"},
      {"status = running\ntime = \n", "line 2: time"},
      {"status = running\nstep = -5\n", "line 2: step"},
      {"status = running\nstep = 99999999999999999999999\n", "line 2: step"},
      {"status = running\nstep = 12.5\n", "line 2: step"},
      {"status = running\neta_s = " + std::string(100, '9') + "\n", "line 2: eta_s"},
      {std::string("status = running\nstep = 1\0 2\n", 26), "line 2: step"},
      {std::string(kMaxProgressBytes + 1, 'x'), "bytes; a progress file has at most"},
      {good.substr(0, good.size() / 2), ""},  // cut anywhere: only "never throws" is checked
  };
  for (const auto& [text, expected] : corpus) {
    std::string error;
    std::optional<Progress> p;
    ASSERT_NO_THROW(p = parse_progress(text, &error)) << text.substr(0, 60);
    if (expected.empty()) continue;
    EXPECT_FALSE(p) << text.substr(0, 60);
    EXPECT_NE(error.find(expected), std::string::npos) << "for \"" << text.substr(0, 60) << "\": " << error;
  }
  // ... and any cut, bit flip or garbage never throws.
  std::mt19937_64 rng(14);
  for (int k = 0; k < 2000; ++k) {
    std::string t = good.substr(0, rng() % (good.size() + 1));
    for (int f = 0; f < 3 && !t.empty(); ++f) t[rng() % t.size()] ^= static_cast<char>(1u << (rng() % 8));
    EXPECT_NO_THROW(parse_progress(t));
  }
  for (int k = 0; k < 200; ++k) {
    std::string t(rng() % 300, '\0');
    for (char& c : t) c = static_cast<char>(rng());
    EXPECT_NO_THROW(parse_progress(t));
  }
}

TEST(Progress, UnreadableFilesGiveAnErrorNamingTheFile) {
  const fs::path d = temp_dir("hostile");
  std::string error;
  EXPECT_FALSE(read_progress(d, &error));
  EXPECT_EQ(error, "") << "an absent file is no error";
  // A directory, a FIFO nobody writes to (must not block) and a huge file in its place.
  fs::create_directory(d / kProgressFile);
  EXPECT_FALSE(read_progress(d, &error));
  fs::remove(d / kProgressFile);
  ASSERT_EQ(::mkfifo((d / kProgressFile).c_str(), 0644), 0);
  EXPECT_FALSE(read_progress(d, &error));
  fs::remove(d / kProgressFile);
  {
    std::ofstream out(d / kProgressFile);
    out << "status = running\n";
    out << std::string(4 * 1024 * 1024, 'z');
  }
  error.clear();
  EXPECT_FALSE(read_progress(d, &error));
  EXPECT_NE(error.find((d / kProgressFile).string()), std::string::npos) << error;
  fs::remove_all(d);
}
