// segwave_synthetic_db OUT.sqlite: writes a small synthetic results database (ratios 0.5, 1, 2,
// two replicas each, plus a running and a pending run) for the plot scripts and their smoke test.
#include <cstdio>
#include <exception>
#include <filesystem>

#include "database.h"
#include "synthetic.h"

int main(int argc, char** argv) {
  using namespace segwave::db;
  if (argc != 2) {
    std::fprintf(stderr, "usage: segwave_synthetic_db OUT.sqlite\n");
    return 2;
  }
  try {
    std::filesystem::remove(argv[1]);
    Database db(argv[1]);
    db.upsert_study("synthetic", "synthetic.toml", "[study]\nname = \"synthetic\"\n");
    for (const double ratio : {0.5, 1.0, 2.0})
      for (int64_t replica = 0; replica < 2; ++replica) {
        const RunRow run = test::synthetic_run(ratio, replica, test::synthetic_key(ratio, replica));
        db.ingest_run(run, test::synthetic_log(ratio, run.seed), PlateauWindow{40.0, 60.0});
      }
    RunRow running = test::synthetic_run(3.0, 0, test::synthetic_key(3.0, 0));
    running.status = RunStatus::running;
    running.step = 200000;
    running.time = 20.0;
    db.ingest_run(running, test::synthetic_log(3.0, running.seed, 41), PlateauWindow{40.0, 60.0});
    RunRow pending = test::synthetic_run(0.25, 0, test::synthetic_key(0.25, 0));
    pending.status = RunStatus::pending;
    pending.step = 0;
    pending.time = 0;
    db.upsert_run(pending);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "segwave_synthetic_db: %s\n", e.what());
    return 1;
  }
  return 0;
}
