#include "study_helpers.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "process.h"

namespace segwave::e2e {

namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) { return e2e::slurp(p.string()); }
}  // namespace

fs::path study_dir(const std::string& name, const std::string& from, const std::string& to) {
  const fs::path d = fs::path(SEGWAVE_TEST_TMP) / "study" / (name + "-" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  std::string text = slurp(fs::path(SEGWAVE_SOURCE_DIR) / "examples" / "tiny.toml");
  if (!from.empty()) {
    const auto at = text.find(from);
    if (at == std::string::npos) throw std::runtime_error("tiny.toml has no \"" + from + "\"");
    text.replace(at, from.size(), to);
  }
  std::ofstream(d / "tiny.toml") << text;
  return d;
}

int study(const fs::path& dir, const std::vector<std::string>& args, const std::string& out) {
  std::vector<std::string> argv = {SEGWAVE_STUDY_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  fs::remove(dir / out);
  return e2e::wait_exit(e2e::spawn(argv, (dir / out).string()));
}

std::string all_queries(const fs::path& dir, const fs::path& source) {
  const std::string sweep = (source.empty() ? dir / "tiny.toml" : source).string();
  std::string out;
  for (const std::vector<std::string>& q :
       {std::vector<std::string>{"query", "fig2", sweep, "--format", "csv"},
        {"query", "front", sweep, "--ratio", "0.5", "--format", "csv"},
        {"query", "front", sweep, "--ratio", "2", "--format", "csv"},
        {"query", "profile", sweep, "--ratio", "0.5", "--format", "csv"},
        {"query", "profile", sweep, "--ratio", "2", "--format", "json"},
        {"query", "samples", sweep, "--ratio", "1", "--format", "csv"}}) {
    EXPECT_EQ(study(dir, q, "query.out"), 0) << slurp(dir / "query.out");
    out += slurp(dir / "query.out");
  }
  return out;
}

const Reference& reference() {
  static Reference r = [] {
    Reference ref;
    ref.dir = study_dir("reference");
    const auto t0 = std::chrono::steady_clock::now();
    const int code = study(ref.dir, {"run", (ref.dir / "tiny.toml").string()});
    ref.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (code != 0) throw std::runtime_error("reference study failed: " + slurp(ref.dir / "study.out"));
    ref.queries = all_queries(ref.dir);
    return ref;
  }();
  return r;
}

std::vector<pid_t> find_workers(const fs::path& dir) {
  std::vector<pid_t> pids;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmd = slurp(e.path() / "cmdline");
    std::replace(cmd.begin(), cmd.end(), '\0', ' ');
    if (cmd.find(" worker ") != std::string::npos && cmd.find(dir.string()) != std::string::npos)
      pids.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return pids;
}

pid_t find_worker(const fs::path& dir) {
  const std::vector<pid_t> pids = find_workers(dir);
  return pids.empty() ? -1 : pids.front();
}

int count_of(const std::string& text, const std::string& word) {
  int n = 0;
  for (std::size_t at = text.find(word); at != std::string::npos; at = text.find(word, at + 1)) ++n;
  return n;
}

bool wait_until(double seconds, const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return done();
}

}  // namespace segwave::e2e
