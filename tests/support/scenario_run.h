// Runs a shipped scenario in process (optionally edited) and returns its summary and
// the SOC range seen, for whole-run tests.
#pragma once

#include <algorithm>
#include <functional>
#include <string>

#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/runner.h"
#include "orchestrator/core/summary.h"
#include "plant/common/units.h"
#include "support/temp_dir.h"

namespace phevsim::testing {

struct Outcome {
  results::RunSummary summary;
  double min_soc_pct = 100, max_soc_pct = 0;
};

class SocRange final : public StepObserver {
 public:
  void on_step(const Measurement&, const Command&, const StepRecord& r) override {
    lo = std::min(lo, r.soc_pct);
    hi = std::max(hi, r.soc_pct);
  }
  double lo = 100, hi = 0;
};

inline Outcome run(const std::string& scenario_file, const std::function<void(config::ScenarioSpec*)>& edit = {}) {
  LoadedScenario s = load_scenario(source_path("orchestrator/data/scenarios/" + scenario_file));
  if (edit) {
    edit(&s.spec);
    s.cycle = resolve_cycle(s.spec.cycle(), parent_dir(s.path));
    s.sampled = sample_cycle(s.cycle, s.spec.step_ns());
  }
  Simulation sim = make_simulation(s);
  SummaryBuilder summary(s.spec.name(), s.sampled.name, s.spec.controller().name(),
                         s.spec.step_ns() * units::kSecondsPerNanosecond);
  SocRange soc;
  run_steps(sim, s.sampled, {&summary, &soc});
  return Outcome{summary.finish(sim.params, sim.state), soc.lo, soc.hi};
}

}  // namespace phevsim::testing
