// The per-step trace as CSV (units in the column names), built in memory by an
// observer and written atomically at the end so no half-written file is ever left.
#pragma once

#include <string>

#include "orchestrator/core/step_observer.h"

namespace phevsim {

class TraceWriter final : public StepObserver {
 public:
  // Keeps one row every `every_n_steps` steps; `expected_steps` sizes the buffer.
  TraceWriter(uint64_t step_ns, uint64_t every_n_steps, uint64_t expected_steps);
  void on_step(const Measurement& m, const Command& c, const StepRecord& r) override;
  const std::string& csv() const { return text_; }
  static const char* header();

 private:
  uint64_t step_ns_;
  uint64_t every_;
  double cumulative_fuel_g_ = 0;
  std::string text_;
};

}  // namespace phevsim
