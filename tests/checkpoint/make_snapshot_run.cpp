// Writes a tiny run directory for the smoke test of scripts/plot_cross_sections.py:
// RUN_DIR/snapshots/snapshot-<step>.h5 at four steps of a small falling bed, and snapshots.xdmf.
#include <exception>
#include <filesystem>
#include <iostream>

#include "scene.h"
#include "simulation.h"
#include "snapshot.h"

int main(int argc, char** argv) {
  using namespace segwave;
  if (argc != 2) {
    std::cerr << "usage: make_snapshot_run RUN_DIR\n";
    return 2;
  }
  try {
    SimulationParams p;  // the paper's particles in a 24 mm drum (about 700 particles)
    p.drum.radius = 0.012;
    p.drum.length = 0.030;
    p.scene.n_total = 0;
    p.scene.species[kSmall].density = 0.5 * p.scene.species[kLarge].density;
    p.numerics.threads = 1;
    const std::filesystem::path dir = std::filesystem::path(argv[1]) / "snapshots";
    std::filesystem::remove_all(dir);
    Simulation sim(place_particles(p));
    for (int k = 0; k < 4; ++k) {
      if (k > 0) sim.run(100);
      write_snapshot(dir, sim.state());
    }
    write_xdmf_series(dir);
  } catch (const std::exception& e) {
    std::cerr << "make_snapshot_run: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
