// The `study` command on examples/tiny.toml, as the end-to-end tests drive it: a fresh study
// directory, a command run to its end, every query output, and one uninterrupted reference
// study per test process to compare against.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace segwave::e2e {

// A fresh directory holding examples/tiny.toml, with `from` replaced by `to` when given.
std::filesystem::path study_dir(const std::string& name, const std::string& from = "", const std::string& to = "");

// Runs `study ARGS...` to its end, its output in dir/out (replaced); returns the exit code.
int study(const std::filesystem::path& dir, const std::vector<std::string>& args,
          const std::string& out = "study.out");

// Every query output of the finished tiny study in `dir`, concatenated: of its sweep file, or of
// `source` (a results database or a directory holding one) in its place.
std::string all_queries(const std::filesystem::path& dir, const std::filesystem::path& source = {});

struct Reference {
  std::filesystem::path dir;
  std::string queries;
  double wall_seconds = 0;
};
// The tiny study run once, uninterrupted (computed on first use, once per process).
const Reference& reference();

// Pids of the running `study worker` processes whose command line names `dir`.
std::vector<pid_t> find_workers(const std::filesystem::path& dir);
// The first of them; -1 if none.
pid_t find_worker(const std::filesystem::path& dir);

// How often `word` occurs in `text`.
int count_of(const std::string& text, const std::string& word);

// Calls `done` every 5 ms until it returns true (then true) or `seconds` have passed (false).
bool wait_until(double seconds, const std::function<bool()>& done);

}  // namespace segwave::e2e
