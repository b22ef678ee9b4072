// Reads a LAMMPS data file of atom_style sphere (the reference decks' settled bed) into a
// SimulationState, so that segwave and LAMMPS can start from the very same particles.
#pragma once

#include <string>

#include "state.h"

namespace segwave {

// Atoms lines "id type diameter density x y z", optional Velocities "id vx vy vz wx wy wz".
// The type with the smaller diameter becomes kSmall. The species diameters and densities of
// `params` are replaced by those found in the file (each type must be uniform). Throws
// std::runtime_error naming the file and line on malformed input.
SimulationState read_lammps_data(const std::string& path, const SimulationParams& params);

}  // namespace segwave
