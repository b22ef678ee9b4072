// Recording observations: one sample of every observable into SimulationState::observations.
#pragma once

#include "observables.h"

namespace segwave {

class Simulation;

// Appends a sample of the simulation's current state to its observation log, with the
// settings of params.observe.
void record_sample(Simulation& sim);

}  // namespace segwave
