// Reads LAMMPS files: a data file of atom_style sphere (the reference decks' settled bed) into a
// SimulationState, so that segwave and LAMMPS can start from the very same particles; and the
// atoms of a data file or of one frame of a text dump, for measuring another code's output
// (`study observe`).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "state.h"

namespace segwave {

// Atoms as a LAMMPS file gives them, in ascending id order. SI units as written (the reference
// decks use `units si`). Optional columns are empty when the file has none.
struct LammpsAtoms {
  int64_t timestep = 0;          // the dump frame's timestep; 0 for a data file
  std::vector<int64_t> id;
  std::vector<int> type;
  std::vector<Vec3> position;
  std::vector<double> radius;    // from a diameter or radius column
  std::vector<double> density;   // data files (atom_style sphere)
  std::vector<double> mass;      // dumps with a mass column
  std::vector<Vec3> velocity;    // data files with a Velocities section; dumps with vx vy vz
  std::vector<Vec3> omega;       // data files with a Velocities section; dumps with omegax omegay omegaz
};

// Atoms lines "id type diameter density x y z", optional Velocities "id vx vy vz wx wy wz".
// Throws std::runtime_error naming the file and line on malformed input.
LammpsAtoms read_lammps_data_atoms(const std::string& path);

// One frame of a text dump ("ITEM: TIMESTEP", "ITEM: NUMBER OF ATOMS", "ITEM: BOX BOUNDS",
// "ITEM: ATOMS id type x y z ..."): the frame of `timestep`, or the last one. Columns id, type
// and x y z (or xu yu zu, or xs ys zs scaled by the box) are required; radius or diameter, mass,
// vx vy vz and omegax omegay omegaz are read when present. Throws std::runtime_error naming the
// file, line and what is wrong.
LammpsAtoms read_lammps_dump(const std::string& path, std::optional<int64_t> timestep = std::nullopt);

// A data file as a SimulationState: the type with the smaller diameter becomes kSmall. The
// species diameters and densities of `params` are replaced by those found in the file (each
// type must be uniform; exactly two types). Throws std::runtime_error naming the file.
SimulationState read_lammps_data(const std::string& path, const SimulationParams& params);

}  // namespace segwave
