// Recording observations: one sample of every registered observable (engine/observable_registry.h)
// into an ObservationLog, from a running Simulation (record_sample) or from a configuration read
// from a file (observe_configuration).
#pragma once

#include <optional>

#include "observables.h"

namespace segwave {

class Simulation;
struct DerivedConstants;

// One configuration and what the compute functions derive from it, each computed once, when
// first asked for. With a Simulation, the engine's contact statistics of its last step and its
// neighbour list are used; without, both come from the positions (skin-0 neighbour list).
class SampleContext {
 public:
  explicit SampleContext(const Simulation& sim);
  // `params` supplies the drum, the analysis settings and the seed; `constants` the masses for
  // the kinetic energy (nullptr: the kinetic energy is NaN).
  SampleContext(const SimulationState& state, const SimulationParams& params, const DerivedConstants* constants);

  const SimulationState& state() const { return state_; }
  const SimulationParams& params() const { return params_; }
  const Simulation* simulation() const { return sim_; }
  const DerivedConstants* constants() const { return constants_; }

  const SegregationProfile& profile();
  const SegregationWave& wave(HalfDrum side);
  const ContactStats& contacts();
  const FreeSurface& surface();
  const FlowingLayer& flow();

 private:
  const Simulation* sim_ = nullptr;
  const SimulationState& state_;
  const SimulationParams& params_;
  const DerivedConstants* constants_ = nullptr;
  std::optional<SegregationProfile> profile_;
  std::optional<SegregationWave> wave_[2];
  std::optional<ContactStats> contacts_;
  std::optional<FreeSurface> surface_;
  std::optional<FlowingLayer> flow_;
};

// Appends one sample of `context` to `log`: step, time, and every registered column (the slice
// centres on the first sample). Throws std::invalid_argument when the log's columns are
// inconsistent or its slices differ from the profile's.
void append_sample(SampleContext& context, ObservationLog& log);

// Appends a sample of the simulation's current state to its observation log, with the
// settings of params.observe.
void record_sample(Simulation& sim);

// One sample of a configuration read from a file (study observe): a log of one sample.
ObservationLog observe_configuration(const SimulationState& state, const SimulationParams& params,
                                     const DerivedConstants* constants);

// Throws std::invalid_argument naming the first column whose length disagrees with the log's
// samples (and slices), or a non-finite time or slice centre.
void check_log(const ObservationLog& log);

}  // namespace segwave
