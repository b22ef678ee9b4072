// `study`: the segwave command line.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "checkpoint.h"
#include "commands.h"
#include "database.h"
#include "sweep.h"
#include "simulation.h"
#include "version.h"

namespace {

const char* kUsage =
    "usage: study <command> [options]\n"
    "\n"
    "segwave: deterministic DEM of a binary granular mixture in a rotating drum\n"
    "(Dury & Ristow 1999, radial segregation through axial migration).\n"
    "\n"
    "commands:\n"
    "  drum     run one drum simulation with live progress and observables\n"
    "  bench    time the paper scene and print particle-steps per second\n"
    "  stability  bisect the steps per contact at which a drum blows up, per integrator (the stability map)\n"
    "  run      run a sweep (study run SWEEP [--jobs N] [--threads T] [--executor local|slurm]); the same\n"
    "           command resumes it\n"
    "  plan     what a sweep costs: per run dt, steps, particle-steps, estimated wall time; core-hours\n"
    "  status   runs of a sweep: done / running / pending / failed, progress, q_inf\n"
    "  query    fig2 | status | front | profile | samples SWEEP [--ratio R] [--format table|csv|json]\n"
    "  reindex  rebuild the sweep's results database from its run directories\n"
    "  observe  every observable of one snapshot, checkpoint or LAMMPS data/dump file (FILE [--format\n"
    "           table|csv|json]; --list for the registry)\n"
    "  export   copy an unfinished study's newest checkpoints into a directory, to continue elsewhere\n"
    "  import   take an exported study into this machine's output directory (then `study run`)\n"
    "  worker   run or resume one run directory (checkpointed; SIGINT/SIGTERM checkpoint and exit)\n"
    "\n"
    "options:\n"
    "  -h, --help     this help; `study <command> --help` for a command's options\n"
    "  --version      version, git commit and build flags\n";

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  const std::string cmd = args[0];
  args.erase(args.begin());
  try {
    if (cmd == "-h" || cmd == "--help" || cmd == "help") {
      std::cout << kUsage;
      return 0;
    }
    if (cmd == "--version") {
      std::cout << "study (segwave) " << segwave::engine_version() << "\ngit commit " << segwave::engine_git_commit()
                << "\nbuild flags " << segwave::engine_build_flags() << "\n";
      return 0;
    }
    if (cmd == "drum") return segwave::cmd_drum(args);
    if (cmd == "bench") return segwave::cmd_bench(args);
    if (cmd == "stability") return segwave::cmd_stability(args);
    if (cmd == "worker") return segwave::cmd_worker(args);
    if (cmd == "run") return segwave::cmd_run(args);
    if (cmd == "status") return segwave::cmd_status(args);
    if (cmd == "query") return segwave::cmd_query(args);
    if (cmd == "reindex") return segwave::cmd_reindex(args);
    if (cmd == "observe") return segwave::cmd_observe(args);
    if (cmd == "plan") return segwave::cmd_plan(args);
    if (cmd == "export") return segwave::cmd_export(args);
    if (cmd == "import") return segwave::cmd_import(args);
    std::cerr << "study: unknown command '" << cmd << "'\n\n" << kUsage;
    return 2;
  } catch (const segwave::UsageError& e) {
    std::cerr << "study " << cmd << ": " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "study " << cmd << ": " << e.what() << "\n";
    return 2;
  } catch (const segwave::SweepError& e) {
    std::cerr << "study " << cmd << ": " << e.what() << "\n";
    return 2;
  } catch (const segwave::db::DatabaseError& e) {
    std::cerr << "study " << cmd << ": " << e.what() << "\n";
    return 2;
  } catch (const segwave::CheckpointMismatch& e) {
    std::cerr << "study " << cmd << ": " << e.what() << "\n";
    return 2;
  } catch (const segwave::BlowUpError& e) {
    std::cerr << "study " << cmd << ": " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "study " << cmd << ": error: " << e.what() << "\n";
    return 1;
  }
}
