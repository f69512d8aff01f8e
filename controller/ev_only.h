// Electric driving only: the engine never starts. Used for the all-electric range and
// for the SOC forecaster's training data (EV-mode SOC use).
#pragma once

#include "controller/energy_manager.h"

namespace phevsim {

class EvOnlyManager final : public EnergyManager {
 public:
  const char* name() const override { return "ev"; }
  void reset(const TripInfo&) override {}
  Command update(const Measurement&) override { return Command{Mode::kEv, 0, 0}; }
};

}  // namespace phevsim
