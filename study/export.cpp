// `study export SWEEP DIR` and `study import SWEEP DIR`: carry a study to another machine. An
// export holds, per run, what continuing it needs and nothing more: params.txt, its newest intact
// checkpoint (for a finished run: the final one, its result), run.log and its snapshots; plus the
// sweep file and a manifest. docs/cluster.md, "Carrying a study to another machine".
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>
#include <stdexcept>

#include "catalogue.h"
#include "checkpoint.h"
#include "cli_util.h"
#include "run_dir.h"
#include "shared_fs.h"
#include "study_lock.h"
#include "sweep.h"
#include "version.h"

namespace po = boost::program_options;

namespace segwave {

namespace fs = std::filesystem;

namespace {

constexpr const char* kExportManifest = "segwave-export.txt";
constexpr const char* kExportFormat = "segwave export 1";

// The newest checkpoint of a run directory that reads and verifies, and its step.
std::optional<std::pair<fs::path, int64_t>> newest_intact(const fs::path& dir, const std::string& key,
                                                          std::vector<std::string>& warnings) {
  const std::vector<fs::path> files = CheckpointStore(dir).list();
  for (auto it = files.rbegin(); it != files.rend(); ++it) {
    try {
      const SimulationState s = read_checkpoint(*it, key);
      return std::make_pair(*it, s.step);
    } catch (const CheckpointError& e) {
      warnings.push_back(std::string(e.what()) + " (skipped; the previous checkpoint is taken)");
    }
  }
  return std::nullopt;
}

void refuse_if_running(const Sweep& sweep) {
  for (const RunSpec& r : sweep.runs) {
    const fs::path dir = sweep.output_dir / "runs" / r.key;
    if (RunLock::held(dir))
      throw std::invalid_argument(dir.string() + ": a worker is running this run; stop the study first (its workers "
                                  "checkpoint), then export or import");
  }
}

void copy_tree(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  if (!fs::is_directory(from, ec)) return;
  fs::create_directories(to);
  for (const auto& e : fs::directory_iterator(from)) {
    const std::string name = e.path().filename().string();
    if (name.find(".tmp") != std::string::npos || !e.is_regular_file()) continue;
    fs::copy_file(e.path(), to / name, fs::copy_options::overwrite_existing);
  }
}

int study_export(const fs::path& sweep_file, const fs::path& target, bool take_over) {
  const Sweep sweep = load_sweep(sweep_file);
  std::fputs(check_study_host(sweep.output_dir, /*writes=*/true, take_over).c_str(), stderr);
  std::error_code ec;
  if (!fs::is_directory(sweep.output_dir / "runs", ec))
    throw std::invalid_argument(sweep.output_dir.string() + ": no run directories to export; run `study run " +
                                sweep_file.string() + "` first");
  if (fs::exists(target, ec))
    throw std::invalid_argument(target.string() + ": exists; an export goes into a new directory");
  const StudyLock lock(sweep.output_dir);
  refuse_if_running(sweep);
  const fs::path tmp = target.string() + temporary_suffix();
  fs::remove_all(tmp);
  fs::create_directories(tmp / "runs");
  std::ostringstream manifest;
  manifest << kExportFormat << "\nstudy = " << sweep.name << "\nfrom_host = " << host_name()
           << "\nfrom_output = " << sweep.output_dir.string() << "\nbuild = " << engine_version() << " "
           << engine_git_commit() << " " << engine_build_flags() << "\n";
  int finished = 0, unfinished = 0, empty = 0;
  std::vector<std::string> warnings;
  for (const RunSpec& r : sweep.runs) {
    const fs::path dir = sweep.output_dir / "runs" / r.key;
    if (!fs::exists(dir / kParamsFile, ec)) {
      ++empty;
      continue;
    }
    const auto newest = newest_intact(dir, r.key, warnings);
    const fs::path out = tmp / "runs" / r.key;
    fs::create_directories(out);
    fs::copy_file(dir / kParamsFile, out / kParamsFile);
    if (fs::exists(dir / kLogFile, ec)) fs::copy_file(dir / kLogFile, out / kLogFile);
    copy_tree(dir / kSnapshotDir, out / kSnapshotDir);
    std::string state = "not started";
    if (newest) {
      fs::copy_file(newest->first, out / newest->first.filename());
      read_checkpoint(out / newest->first.filename(), r.key);  // the copy is intact, or this throws
      const RunDirStatus st = inspect_run_dir(dir, r.params, sweep.run.duration);
      state = st.done ? "done" : "unfinished";
      (st.done ? finished : unfinished) += 1;
    } else {
      ++empty;
    }
    manifest << "run = " << r.key << " " << state << " " << (newest ? newest->first.filename().string() : "-") << "\n";
  }
  write_file_atomic(tmp / "sweep.toml", sweep.text);
  write_file_atomic(tmp / kExportManifest, manifest.str());
  fs::rename(tmp, target);
  for (const auto& w : warnings) std::printf("warning: %s\n", w.c_str());
  std::printf("exported %s to %s: %d finished and %d unfinished run(s) with their newest checkpoint, %d without one\n"
              "on the other machine: `study import SWEEP %s`, then `study run SWEEP`\n",
              sweep.name.c_str(), target.c_str(), finished, unfinished, empty, target.c_str());
  return 0;
}

int study_import(const fs::path& sweep_file, const fs::path& source, bool take_over) {
  const Sweep sweep = load_sweep(sweep_file);
  std::error_code ec;
  std::string manifest;
  try {
    manifest = read_text_file(source / kExportManifest);
  } catch (const std::exception&) {
    throw std::invalid_argument(source.string() + ": not a segwave export (no " + kExportManifest + ")");
  }
  if (manifest.rfind(std::string(kExportFormat) + "\n", 0) != 0)
    throw std::invalid_argument((source / kExportManifest).string() + ": not a \"" + kExportFormat +
                                "\" manifest; allowed: a directory written by `study export`");
  // Everything is checked before anything is copied: the runs must be this sweep's, their
  // parameters the runs', their checkpoints intact.
  std::set<std::string> keys;
  for (const RunSpec& r : sweep.runs) keys.insert(r.key);
  struct Incoming {
    std::size_t run;
    fs::path dir, checkpoint;
    int64_t step = -1;
  };
  std::vector<Incoming> incoming;
  for (const auto& e : fs::directory_iterator(source / "runs", ec)) {
    const std::string key = e.path().filename().string();
    std::size_t k = 0;
    while (k < sweep.runs.size() && sweep.runs[k].key != key) ++k;
    if (k == sweep.runs.size())
      throw std::invalid_argument(e.path().string() + ": run " + key + " is not a run of " + sweep_file.string() +
                                  " (another sweep file, or changed parameters?); nothing imported");
    Incoming in{k, e.path(), {}, -1};
    try {
      if (read_text_file(e.path() / kParamsFile) != canonical_text(sweep.runs[k].params))
        throw std::invalid_argument("other parameters than run " + key);
      const std::vector<fs::path> files = CheckpointStore(e.path()).list();
      if (!files.empty()) {
        in.checkpoint = files.back();
        in.step = read_checkpoint(in.checkpoint, key).step;  // intact, or this throws
      }
    } catch (const std::exception& x) {
      throw std::invalid_argument(e.path().string() + ": " + x.what() + "; nothing imported");
    }
    incoming.push_back(in);
  }
  if (ec) throw std::invalid_argument((source / "runs").string() + ": cannot read: " + ec.message());
  if (const auto at = manifest.find("\nbuild = "); at != std::string::npos) {
    const std::string build = manifest.substr(at + 9, manifest.find('\n', at + 9) - at - 9);
    const std::string ours = std::string(engine_version()) + " " + engine_git_commit() + " " + engine_build_flags();
    if (build != ours)
      std::printf("warning: exported by build %s; this is %s: its workers refuse to resume these checkpoints "
                  "unless `study run --allow-version-change`\n",
                  build.c_str(), ours.c_str());
  }

  Catalogue::prepare_output(sweep);
  std::fputs(check_study_host(sweep.output_dir, /*writes=*/true, take_over).c_str(), stderr);
  const StudyLock lock(sweep.output_dir);
  refuse_if_running(sweep);
  int taken = 0, kept = 0;
  for (const Incoming& in : incoming) {
    const RunSpec& r = sweep.runs[in.run];
    const fs::path dir = sweep.output_dir / "runs" / r.key;
    prepare_run_dir(dir, r.params);
    std::vector<std::string> warnings;
    const auto local = newest_intact(dir, r.key, warnings);
    if (in.step < 0 || (local && local->second >= in.step)) {
      ++kept;  // this machine's run is as far or further: left as it is
      continue;
    }
    // Into place atomically: a temporary name in the run directory, then rename.
    const fs::path tmp = dir / (in.checkpoint.filename().string() + ".import" + temporary_suffix());
    fs::copy_file(in.checkpoint, tmp, fs::copy_options::overwrite_existing);
    fs::rename(tmp, dir / in.checkpoint.filename());
    if (!fs::exists(dir / kLogFile, ec) && fs::exists(in.dir / kLogFile, ec)) fs::copy_file(in.dir / kLogFile, dir / kLogFile);
    copy_tree(in.dir / kSnapshotDir, dir / kSnapshotDir);
    fs::remove(dir / kFailedFile);
    ++taken;
  }
  {
    Catalogue cat(sweep, /*create=*/true);
    cat.record_study();
    for (std::size_t k = 0; k < sweep.runs.size(); ++k) cat.ingest(k);
  }
  std::printf("imported %d run(s) into %s (%d left as they were: this machine's were as far or further); "
              "`study run %s` continues the study\n",
              taken, sweep.output_dir.c_str(), kept, sweep_file.c_str());
  return 0;
}

po::positional_options_description two(const char* a, const char* b) {
  po::positional_options_description pos;
  pos.add(a, 1);
  pos.add(b, 1);
  return pos;
}

}  // namespace

int cmd_export(const std::vector<std::string>& args) {
  std::string sweep, dir;
  bool take_over = false;
  po::options_description desc("export options");
  desc.add_options()("sweep", po::value(&sweep)->required(), "sweep file (positional)")(
      "dir", po::value(&dir)->required(), "a new directory to write the export into (positional)");
  add_take_over_option(desc, &take_over);
  po::variables_map vm;
  const auto pos = two("sweep", "dir");
  if (!parse_options("export", args, desc, vm, &pos)) return 0;
  return study_export(sweep, dir, take_over);
}

int cmd_import(const std::vector<std::string>& args) {
  std::string sweep, dir;
  bool take_over = false;
  po::options_description desc("import options");
  desc.add_options()("sweep", po::value(&sweep)->required(), "sweep file (positional)")(
      "dir", po::value(&dir)->required(), "a directory written by `study export` (positional)");
  add_take_over_option(desc, &take_over);
  po::variables_map vm;
  const auto pos = two("sweep", "dir");
  if (!parse_options("import", args, desc, vm, &pos)) return 0;
  return study_import(sweep, dir, take_over);
}

}  // namespace segwave
