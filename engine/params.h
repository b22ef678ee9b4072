// Plain parameter structs of one simulation. SI units throughout (m, kg, s, rad).
// Defaults are the paper's scene (Dury & Ristow 1999) and the documented choices of
// docs/physics.md. The engine reads no sweep or TOML file: callers fill these structs (through the
// parameter table, param_table.h); it parses only its own formats (the canonical text of
// params.txt, checkpoints, snapshots, LAMMPS data files).
#pragma once

#include <cstdint>
#include <numbers>
#include <string>
#include <variant>
#include <vector>

#include "integrators.h"

namespace segwave {

// Species index: 0 = small particles (z < 0 initially), 1 = large particles (z > 0).
inline constexpr int kSmall = 0;
inline constexpr int kLarge = 1;
inline constexpr int kNumSpecies = 2;

struct SpeciesParams {
  double diameter;  // [m]
  double density;   // [kg/m^3]
};

// The volume of a sphere of this diameter [m^3] (pi / 6 d^3, the one formula of the scene's
// counts and the masses).
inline double sphere_volume_of_diameter(double diameter) {
  return std::numbers::pi / 6.0 * diameter * diameter * diameter;
}

struct DrumParams {
  double radius = 0.035;   // inner radius of the mantle [m]
  double length = 0.070;   // distance between the two end caps [m]; caps at z = -length/2, +length/2
  double omega = 1.5;      // rotation rate about +z [rad/s], switched on at t = 0
  double gravity = 9.81;   // acceleration along -y [m/s^2]
};

enum class WallFriction : int {
  spring = 0,   // F_t = -k_s xi, xi the integral of the slip, truncated at mu_pw |F_n| (seed)
  viscous = 1,  // F_t = -gamma_s v_t, capped at mu_pw |F_n|, no history
};

struct ContactParams {
  double k_n = 8000.0;            // normal stiffness before stiffness_scale [N/m]
  double restitution_pp = 0.58;   // particle-particle coefficient of restitution
  double restitution_pw = 0.76;   // particle-wall coefficient of restitution
  double mu_pp = 0.5;             // Coulomb coefficient, particle-particle
  double mu_pw = 0.5;             // Coulomb coefficient, particle-wall
  double k_s_ratio = 2.0 / 7.0;   // wall tangential spring k_s = k_s_ratio * k_n (scaled)
  double gamma_s_ratio = 1.0;     // particle-particle gamma_s = gamma_s_ratio * gamma_n(pair)
  bool clip_attraction = false;   // false: seed formula, dashpot may pull at contact end
  // Particle-wall tangential law: the seed's static-friction spring (history per particle and
  // wall surface), or the particle-particle viscous law applied to the wall (no history),
  // gamma_s = gamma_s_ratio * gamma_n(wall), capped at mu_pw |F_n|.
  WallFriction wall_friction = WallFriction::spring;
  // Particles rotate (seed). false: no torques, the angular velocities stay zero, and the
  // tangential (rolling) mass of a contact is m_eff instead of 2/7 m_eff.
  bool rotation = true;
};

struct NumericsParams {
  double dt = 0.0;                  // time step [s]; 0 = t_c,min / steps_per_contact
  double steps_per_contact = 20.0;  // used when dt == 0
  double stiffness_scale = 1.0;     // multiplies k_n (and so k_s)
  Integrator integrator = Integrator::velocity_verlet;
  double skin = 0.0;                // Verlet skin [m]; 0 = 0.1 * smallest diameter (measured fastest)
  bool allow_unstable_dt = false;   // run even if dt exceeds a stability limit (warns)
  double blowup_overlap_fraction = 0.25;  // overlap / smaller radius that stops a run
  int threads = 0;                  // OpenMP threads; 0 = OpenMP default
};

struct SceneParams {
  SpeciesParams species[kNumSpecies] = {{0.002, 1300.0}, {0.003, 1300.0}};
  // Particle counts. If both n_small and n_large are > 0 they are used as given; else if
  // n_total > 0 it is split at equal bed volumes of the two species; else counts follow
  // from the drum volume, fill_fraction and solid_fraction.
  int64_t n_small = 0;
  int64_t n_large = 0;
  int64_t n_total = 13300;
  double fill_fraction = 0.5;     // fraction of the drum volume the settled bed occupies
  double solid_fraction = 0.64;   // assumed solid fraction of the settled bed
  uint64_t seed = 1;              // placement jitter
  // Settling in the resting drum ends when the rms particle speed sqrt(<|v|^2>) (unweighted,
  // so independent of the densities) falls below settle_speed_fraction * sqrt(g d_small)
  // (checked every 200 steps, after at least 0.05 s) ...
  double settle_speed_fraction = 0.01;
  double settle_max_time = 3.0;   // ... or fails after this much simulated time [s]
};

struct SegregationParams {
  double slice_width = 0.005;   // axial slice width [m]
  int rings = 6;                // concentric rings of equal width R / rings
  int min_species_count = 10;   // a slice with fewer particles of either species reads q = 0
  int shuffles = 32;            // random relabellings per slice for the noise floor q_floor
};

struct FrontParams {
  double threshold = 0.1;              // q_v1 above which a slice belongs to the schema-1 front (front_v1)
  double penetration_fraction = 0.05;  // large share of particle volume that counts as penetrated
  double margin = 3.0;                 // a wave slice's q exceeds q_floor by this many floor spreads ...
  double min_excess = 0.1;             // ... and its q_excess reaches this
};

struct ObservationSettings {
  double sample_interval = 0.5;  // simulated time between recorded samples [s]
  SegregationParams segregation;
  FrontParams front;
};

struct SimulationParams {
  DrumParams drum;
  ContactParams contact;
  NumericsParams numerics;
  SceneParams scene;
  ObservationSettings observe;
};

// The small species' density as `ratio` times the large one's (the density ratio of the paper's
// sweep, rho_small / rho_large): the one place that rule is written.
void set_density_ratio(SimulationParams& p, double ratio);

// One parameter's value as a sweep axis carries it (study/sweep.h, the database's axes column):
// a number, a flag, or a name (numerics.integrator, contact.wall_friction).
using AxisValue = std::variant<double, bool, std::string>;

// Canonical "key = value" text (sorted keys, 17 significant digits): identical for equal
// parameters however they were written. One line per entry of the parameter table
// (param_table.h) but `numerics.threads`, which never changes results.
std::string canonical_text(const SimulationParams& p);
// Inverse of canonical_text: parses its "key = value" lines back into parameters, bit for bit
// (17 significant digits round-trip every double). Throws std::invalid_argument on a missing,
// unknown or malformed key.
SimulationParams params_from_canonical_text(const std::string& text);
// 64-bit FNV-1a of canonical_text, as 16 hex digits.
std::string params_hash(const SimulationParams& p);

const char* integrator_name(Integrator integrator);
// Throws std::invalid_argument listing the allowed names (and why symplectic_euler is gone).
Integrator integrator_from_name(const std::string& name);
// The allowed names, quoted, comma-separated: "\"velocity_verlet\", \"predictor_verlet\"".
std::string integrator_names();
const char* wall_friction_name(WallFriction law);
// Every wall friction law, in the order of the enum.
std::vector<WallFriction> all_wall_frictions();
// Throws std::invalid_argument listing the allowed names.
WallFriction wall_friction_from_name(const std::string& name);

}  // namespace segwave
