// `phevsim predictor`: the EV-mode SOC forecaster's training data and training
// (docs/predictor.md).
#pragma once

#include <string>
#include <vector>

namespace phevsim {

std::string predictor_usage();

// `predictor dataset ...` and `predictor train ...`; returns the exit status. Throws
// phevsim::Error on bad arguments or input.
int run_predictor_command(const std::vector<std::string>& args);

}  // namespace phevsim
