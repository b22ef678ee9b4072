// Named scenes for the command line: the paper's drum and a reduced demo drum.
#pragma once

#include <string>

#include "params.h"

namespace segwave {

// "paper": 70 mm x 70 mm drum, 13,300 particles. "demo": the same particles in a drum of half
// the diameter and length (about 1,700 particles), for quick looks. `ratio` sets the small
// particles' density to ratio * large density. Throws std::invalid_argument for other names.
SimulationParams preset_params(const std::string& name, double ratio);

}  // namespace segwave
