// The DEM engine: advances a SimulationState in time. Deterministic: the same state gives
// the same bits after any number of steps for any OpenMP thread count.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "neighbor.h"
#include "param_table.h"  // validate()
#include "state.h"

namespace segwave {

namespace detail {
struct PairKernel;
template <class Report, int kShadowed>
class BlockScheduler;

// What each thread reports to the team after a step (block_scheduler.h).
struct StepReport {
  double max_disp_sq = 0.0;  // largest squared displacement since the list build
  double max_ratio = 0.0;    // overlap / smaller radius, pairs and walls
  double probe = 0.0;        // 0, or NaN once a value is not finite
  int64_t pair_contacts = 0;
  int64_t wall_contacts = 0;
  void add(const StepReport& o);  // this thread's report and another's, as the team's
};

// One thread's scratch of the pair pass: its touching slots this step.
struct alignas(64) PairScratch {  // one cache line or more each: no false sharing
  std::vector<int32_t> touching;
  int64_t n_rest = 0, n_boundary = 0;
};
}

// Per-pair-kind and per-species constants derived from SimulationParams. Pair kind of
// species a, b is a + b (0 small-small, 1 small-large, 2 large-large).
struct DerivedConstants {
  double k_n = 0;                 // scaled normal stiffness [N/m]
  double k_s = 0;                 // wall tangential spring [N/m]
  double dt = 0;                  // time step [s]
  double skin = 0;                // Verlet skin [m]
  double mass[kNumSpecies] = {};
  double inv_mass[kNumSpecies] = {};
  double inv_inertia[kNumSpecies] = {};  // 1 / (2/5 m r^2); 0 without rotation
  double radius[kNumSpecies] = {};
  double gamma_n_pp[3] = {};      // per pair kind [kg/s]
  double gamma_s_pp[3] = {};      // per pair kind [kg/s]
  double gamma_n_pw[kNumSpecies] = {};
  double gamma_s_pw[kNumSpecies] = {};  // viscous wall law: gamma_s_ratio * gamma_n_pw [kg/s]
  double contact_time_pp[3] = {};
  double contact_time_pw[kNumSpecies] = {};
  bool species_present[kNumSpecies] = {};
  Integrator integrator = Integrator::velocity_verlet;
  WallFriction wall_friction = WallFriction::spring;
  bool rotation = true;
  double mu_pp = 0, mu_pw = 0;  // Coulomb coefficients (0: no tangential force at all)
  // A contact's tangential (rolling) mass over m_eff: 2/7 with rotation (1/m_t = 1/m_eff +
  // r_i^2/I_i + r_j^2/I_j), 1 without.
  double tangential_mass_factor = 2.0 / 7.0;
  // How much the integrator's error weighs the dissipative forces in its stability limits
  // (docs/physics.md): the policy's damping_weight (integrators.h), 1 for velocity Verlet, 2 for
  // predictor Verlet.
  double damping_weight = 1.0;
};

// Constants for the species present (counts > 0 in `present`). dt resolved from
// steps_per_contact when numerics.dt == 0.
DerivedConstants derive_constants(const SimulationParams& p, const bool present[kNumSpecies]);

// One of the explicit-integration limits of docs/physics.md, for the worst pair.
struct StabilityLimit {
  std::string name;       // "normal contact", "wall tangential spring" or "viscous wall tangential",
                          // "viscous tangential" (with the formula)
  std::string pair;       // which pair kind or species sets it
  double value;           // the dimensionless number at the current dt
  double limit;           // the value at which the method fails
  double max_dt;          // largest stable dt [s]
};
// The limits that apply to the constants' integrator and laws: normal contact, the wall's
// tangential law (spring or viscous) and the particle-particle viscous tangential law.
std::vector<StabilityLimit> stability_limits(const DerivedConstants& c);

// Thrown when a run becomes unphysical; the state must not be saved.
class BlowUpError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Wall-clock seconds spent in each part of the step since construction (for benchmarks).
struct StepTimings {
  double integrate = 0;  // the integrator's opening kick and drift
  double pairs = 0;      // pass 1: particle-particle contacts (as thread 0 sees it)
  double gather = 0;     // pass 2: walls, gravity, closing update, and the wait for the slowest thread
  double rebuild = 0;    // neighbour-list rebuilds (sorting included)
};

struct StepStats {
  double max_overlap_ratio = 0;   // max overlap / smaller radius over the last step's contacts
  int64_t pair_contacts = 0;      // particle-particle contacts in the last step
  int64_t wall_contacts = 0;
  int64_t pair_contacts_total = 0;  // particle-particle contacts summed over all steps so far
};

class Simulation {
 public:
  // Takes the state over. A state with no forces yet (force.empty()) gets its neighbour list
  // built and its forces computed; a restored state has its list rebuilt from
  // reference_position. Throws std::invalid_argument when dt violates a stability limit and
  // numerics.allow_unstable_dt is false (warnings go to `warnings()` otherwise).
  explicit Simulation(SimulationState state);
  ~Simulation();
  Simulation(Simulation&&) noexcept;
  Simulation& operator=(Simulation&&) noexcept;

  // Advances n steps. `omega_on` false keeps the drum at rest (settling). The same bits as n
  // calls of step(); run() is faster with several threads (fewer waits, see advance()).
  void run(int64_t n, bool omega_on = true);
  void step(bool omega_on = true);
  // OpenMP threads for the following calls (0 = OpenMP default; numerics.threads). Results do
  // not depend on it, not even when it changes between calls of run() (tested).
  void set_threads(int threads);

  const SimulationState& state() const { return state_; }
  // For the observation log only: particle arrays must not be changed through it (the
  // engine keeps derived copies of them: sorted order, neighbour list, shadow copies).
  SimulationState& mutable_state() { return state_; }
  const DerivedConstants& constants() const { return c_; }
  const NeighborList& neighbors() const { return list_; }
  const StepStats& last_stats() const { return stats_; }
  const StepTimings& timings() const { return timings_; }
  const std::vector<std::string>& warnings() const { return warnings_; }
  // Which pair kernel runs: "sse2" or "avx2" (engine/pair_kernel.h; the same bits either way).
  const char* simd_kernel() const;

  // Restarts the clock at t = 0 (end of settling) without touching particles.
  void reset_clock();

  // A frictionless divider plate at z = 0 that keeps small particles in z < 0 and large ones
  // in z > 0 (normal law of the walls, no tangential force). Used while settling, removed at
  // t = 0, like the divider of an experiment; not part of the state.
  void set_divider(bool on) { divider_ = on; }

 public:
  enum class Update { none, half_kick };  // what pass 2 does after the forces

 private:
  enum class Mode { forces_only, steps };
  struct Outcome {
    int64_t steps;  // steps completed
    enum class Stop { done, rebuild, blowup } stop;
  };
  void rebuild_neighbors(bool resort);
  // Up to m steps in one parallel region (m = 1 and forces_only: the forces at the current
  // positions only, no step). `drifted`: the opening kick and drift of the first step are done. Stops early when the list must be rebuilt (the next step's drift done) or
  // when a step blew up (found one step late; the state is then past it).
  Outcome advance(int64_t m, double wall_omega, Mode mode, bool drifted);
  void run_steps(int64_t n, bool omega_on, bool lagged, bool drifted);
  void count_steps(int64_t k, bool omega_on);
  void rewind_point(bool save);  // state -> rewind_ (save) or back
  [[noreturn]] void report_blowup() const;
  // The arrays the boundary rows read from the shadow copies: x, v, w.
  std::array<const double*, 3> shadow_sources() const;

  SimulationState state_;
  DerivedConstants c_;
  NeighborList list_;
  StepStats stats_;
  StepTimings timings_;
  std::vector<std::string> warnings_;
  // Scratch of the pair pass, never part of the state: the pair kind of each slot (species
  // a + b, set at list builds); per thread, its touching slots this step.
  std::vector<uint8_t> slot_kind_;
  std::vector<detail::PairScratch> scratch_;
  // The thread team: blocks, their rebalancing, shadow copies and hand-overs (block_scheduler.h).
  using Team = detail::BlockScheduler<detail::StepReport, 3>;
  std::unique_ptr<Team> team_;
  // The state at the start of a region of several steps, to repeat them from after a blow-up.
  struct RewindPoint {
    std::vector<Vec3> position, velocity, omega, force, torque;
    std::array<std::vector<Vec3>, kNumWallSurfaces> wall_spring;
    std::vector<uint8_t> wall_mask;
    std::vector<Vec3> half_velocity, half_omega;  // an integrator with half_step_arrays, when drifted
    int64_t step = 0;
    double time = 0.0, drum_angle = 0.0;
    bool drifted = false;
  } rewind_;
  // An integrator with half_step_arrays only (integrators.h; predictor_verlet): between the
  // opening kick and the closing one, the velocity arrays
  // hold the predicted v* = v_n + dt a_n (what the forces see) and these the half-step
  // velocities v_n + dt/2 a_n (what the positions moved with, the wall spring's slip, and where
  // the closing kick starts). Scratch, not state: rebuilt by every opening kick.
  std::vector<Vec3> half_velocity_, half_omega_;
  const detail::PairKernel* kernel_ = nullptr;    // SSE2 or AVX2 (same bits)
  // Bit s set where wall_spring[s] may be non-zero (so out-of-contact springs are zeroed once).
  std::vector<uint8_t> wall_mask_;
  bool divider_ = false;
  bool bad_value_ = false;       // a non-finite value appeared in the last step
  double max_ratio_ = 0;         // max overlap / radius (pairs: smaller radius) in the last step
};

// Mean kinetic energy (translation + rotation) per particle [J]. Fixed summation order.
double kinetic_energy(const SimulationState& s, const DerivedConstants& c);

}  // namespace segwave
