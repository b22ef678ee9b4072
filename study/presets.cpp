#include "presets.h"

#include <stdexcept>

namespace segwave {

SimulationParams preset_params(const std::string& name, double ratio) {
  SimulationParams p;  // the paper's defaults
  if (name == "demo") {
    p.drum.radius = 0.0175;
    p.drum.length = 0.035;
    p.scene.n_total = 0;  // counts from fill and solid fraction
  } else if (name != "paper") {
    throw std::invalid_argument("--preset = \"" + name + "\": allowed values are \"paper\", \"demo\"");
  }
  set_density_ratio(p, ratio);
  return p;
}

}  // namespace segwave
