// The per-step trace as CSV (units in the column names), built in memory by an
// observer and written atomically at the end so no half-written file is ever left.
#pragma once

#include <string>

#include "orchestrator/core/step_observer.h"

namespace phevsim {

// Appends `v` followed by ',' exactly as printf's "%.<precision>g" prints it in the C
// locale (the trace's numbers): correctly rounded, round half to even on the exact
// binary value. For precision 1..9 and most magnitudes it formats with integer
// arithmetic (a few times cheaper than printf or std::to_chars with a precision); a
// value within 1e-6 of a rounding tie, and any other case, goes through std::to_chars.
void append_general(std::string& out, double v, int precision);

class TraceWriter final : public StepObserver {
 public:
  // Keeps one row every `every_n_steps` steps; `expected_steps` sizes the buffer. With
  // `controller_signals` each row also has the manager's signals (signal_header()).
  TraceWriter(uint64_t step_ns, uint64_t every_n_steps, uint64_t expected_steps, bool controller_signals = false);
  void on_signals(const ControllerSignals& signals) override { signals_ = signals; }
  void on_step(const Measurement& m, const Command& c, const StepRecord& r) override;
  const std::string& csv() const { return text_; }
  static const char* header();
  // The columns controller_signals adds after header()'s; an empty cell is a signal
  // the manager does not have.
  static const char* signal_header();

 private:
  uint64_t step_ns_;
  uint64_t every_;
  bool controller_signals_;
  ControllerSignals signals_;
  double cumulative_fuel_g_ = 0;
  std::string text_;
};

}  // namespace phevsim
