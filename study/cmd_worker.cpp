// `study worker RUN_DIR`: runs (or resumes) the run whose parameters are in RUN_DIR/params.txt.
#include "cli_util.h"
#include "worker.h"

namespace po = boost::program_options;

namespace segwave {

int cmd_worker(const std::vector<std::string>& args) {
  WorkerOptions o;
  std::string dir;
  po::options_description desc("worker options");
  desc.add_options()
      ("run-dir", po::value(&dir)->required(), "run directory holding params.txt (positional)")
      ("duration", po::value(&o.duration)->default_value(o.duration), "simulated time after rotation starts [s]")
      ("checkpoint-interval", po::value(&o.checkpoint_interval)->default_value(o.checkpoint_interval),
       "simulated seconds between checkpoints (0 = off)")
      ("checkpoint-wall", po::value(&o.checkpoint_wall)->default_value(o.checkpoint_wall),
       "wall-clock seconds between checkpoints (0 = off)")
      ("snapshot-interval", po::value(&o.snapshot_interval)->default_value(o.snapshot_interval),
       "simulated seconds between snapshots in RUN_DIR/snapshots/, with snapshots.xdmf for ParaView (0 = off)")
      ("keep", po::value(&o.keep)->default_value(o.keep), "checkpoints kept")
      ("threads", po::value(&o.threads)->default_value(o.threads), "OpenMP threads (0 = default)")
      ("allow-version-change", po::bool_switch(&o.allow_version_change),
       "resume a checkpoint written by another engine version");
  po::positional_options_description pos;
  pos.add("run-dir", 1);
  po::variables_map vm;
  if (!parse_options("worker", args, desc, vm, &pos)) return 0;
  o.run_dir = dir;
  return run_worker(o);
}

}  // namespace segwave
