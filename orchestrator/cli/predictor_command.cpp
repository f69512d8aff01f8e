#include "orchestrator/cli/predictor_command.h"

#include <sys/stat.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <sstream>

#include "controller/soc_predictor.h"
#include "controller/training/soc_predictor_training.h"
#include "orchestrator/core/command_line.h"
#include "orchestrator/core/config_loader.h"
#include "orchestrator/core/summary.h"
#include "orchestrator/studies/predictor_dataset.h"
#include "orchestrator/studies/predictor_evaluate.h"
#include "plant/common/data_root.h"
#include "plant/common/error.h"
#include "plant/common/files.h"
#include "plant/cycles/drive_cycle.h"

namespace phevsim {

namespace {

const char* const kPlotScript = "controller/data/plot_parity.py";
// Debian's interpreter: the one python3-matplotlib installs for (docs/architecture.md §7).
const char* const kPython = "/usr/bin/python3";
// Bounds of the command-line counts (what a 2-core machine can do in a day and beyond).
constexpr uint64_t kMaxSegments = 1000000;
constexpr uint64_t kMaxRowsPerSegment = 100000;
constexpr uint64_t kMaxThreads = 64;
constexpr uint64_t kMaxEpochs = 100000;
constexpr uint64_t kMaxHiddenWidth = 4096;

std::string fixed(double v, int digits) {
  char b[48];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

uint64_t parse_count(const std::string& option, const std::string& value, uint64_t min, uint64_t max) {
  char* end = nullptr;
  const unsigned long long v = std::strtoull(value.c_str(), &end, 10);
  if (value.empty() || value[0] == '-' || *end != '\0' || v < min || v > max) {
    throw Error(ErrorCode::kConfig, "predictor: " + option + " '" + value + "': expected an integer " +
                                        std::to_string(min) + " ... " + std::to_string(max));
  }
  return v;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

bool parse_dataset_args(const std::vector<std::string>& args, PredictorDatasetOptions* options, std::string* out) {
  CLI::App app;
  app.add_option("--out", *out)->required();
  app.add_option("--seed", options->seed)->check(whole_number_in(0, UINT64_MAX));
  app.add_option("--segments", options->segments)->check(whole_number_in(1, kMaxSegments));
  app.add_option("--rows-per-segment", options->rows_per_segment)->check(whole_number_in(1, kMaxRowsPerSegment));
  app.add_option("--vehicle", options->vehicle_file);
  app.add_option("--threads", options->threads)->check(whole_number_in(1, kMaxThreads));
  return parse_command_line(app, args, "predictor dataset", predictor_usage());
}

int dataset_command(const std::vector<std::string>& args) {
  PredictorDatasetOptions options;
  std::string out;
  if (!parse_dataset_args(args, &options, &out)) return exit_code(ExitStatus::kOk);
  PredictorDatasetStats stats;
  const std::string csv = generate_predictor_dataset(options, &stats);
  write_file_atomically(out, csv);
  std::cout << "wrote " << out << ": " << stats.rows << " rows from " << stats.segments << " EV-mode runs ("
            << stats.simulated_steps << " steps, " << stats.segments_truncated << " stopped at the SOC floor, "
            << stats.segments_without_rows << " without rows) in " << fixed(stats.seconds, 1) << " s\n";
  for (const auto& [cycle, rows] : stats.rows_per_cycle) std::cout << "  " << cycle << ": " << rows << " rows\n";
  return 0;
}

// Names the dataset's cycle ids can stand for: the library and the synthetic kinds.
std::map<uint32_t, std::string> known_cycle_names() {
  std::map<uint32_t, std::string> names;
  std::vector<std::string> all = library_cycle_names();
  all.push_back(kConstantRouteName);
  all.push_back(kSyntheticRouteName);
  for (const auto& n : all) names[predictor_cycle_id(n)] = n;
  return names;
}

std::string metrics_row(const char* split, const PredictorFitMetrics& m) {
  return std::string("| ") + split + " | " + std::to_string(m.rows) + " | " + fixed(m.r2, 4) + " | " +
         fixed(m.delta_r2, 4) + " | " + fixed(m.mae_pct, 3) + " | " + fixed(m.rmse_pct, 3) + " | " +
         fixed(m.max_abs_error_pct, 2) + " |\n";
}

struct TrainArgs {
  PredictorTrainingOptions options;
  std::string data_path, model_path, report_dir;
};

bool parse_train_args(const std::vector<std::string>& args, TrainArgs* out) {
  PredictorTrainingOptions& options = out->options;
  std::string test_cycles, hidden, activation = options.tanh_activation ? "tanh" : "relu";
  CLI::App app;
  app.add_option("--data", out->data_path)->required();
  app.add_option("--out", out->model_path)->required();
  app.add_option("--report", out->report_dir)->required();
  app.add_option("--seed", options.seed)->check(whole_number_in(0, UINT64_MAX));
  CLI::Option* test_option = app.add_option("--test-cycles", test_cycles);
  app.add_option("--epochs", options.max_epochs)->check(whole_number_in(1, kMaxEpochs));
  CLI::Option* hidden_option = app.add_option("--hidden", hidden);
  app.add_option("--activation", activation)->check(CLI::IsMember({"tanh", "relu"}));
  if (!parse_command_line(app, args, "predictor train", predictor_usage())) return false;
  if (test_option->count() > 0) options.test_cycles = split_list(test_cycles);
  if (options.test_cycles.empty()) {
    throw Error(ErrorCode::kConfig,
                "predictor train: --test-cycles needs a cycle name; see 'phevsim predictor --help'");
  }
  if (hidden_option->count() > 0) {
    options.hidden_widths.clear();
    for (const auto& w : split_list(hidden)) {
      options.hidden_widths.push_back(static_cast<int>(parse_count("--hidden", w, 1, kMaxHiddenWidth)));
    }
  }
  options.tanh_activation = activation == "tanh";
  return true;
}

int train_command(const std::vector<std::string>& args) {
  TrainArgs parsed;
  if (!parse_train_args(args, &parsed)) return exit_code(ExitStatus::kOk);
  const PredictorTrainingOptions& options = parsed.options;
  const std::string& data_path = parsed.data_path;
  const std::string& model_path = parsed.model_path;
  const std::string& report_dir = parsed.report_dir;
  const PredictorDataset data = read_predictor_dataset(data_path);
  make_directories(report_dir);
  const PredictorTrainingResult r = train_soc_predictor(data, options, model_path);

  // Predictions of every row, for the plot and for anyone who wants to look further.
  const auto names = known_cycle_names();
  const auto cycle_name = [&](uint32_t id) {
    const auto it = names.find(id);
    return it == names.end() ? "cycle#" + std::to_string(id) : it->second;
  };
  std::string csv = "split,cycle,segment,start_soc_pct,simulated_end_soc_pct,predicted_end_soc_pct\n";
  std::map<std::string, std::map<std::string, size_t>> rows_by_split_cycle;
  std::map<std::string, std::vector<size_t>> test_rows_by_cycle;
  for (size_t i = 0; i < data.rows(); ++i) {
    const std::string cycle = cycle_name(data.cycle_id[i]);
    char b[200];
    std::snprintf(b, sizeof b, "%s,%s,%lld,%.6f,%.6f,%.6f\n", predictor_split_name(r.split[i]), cycle.c_str(),
                  static_cast<long long>(data.segment[i]), data.inputs[i][kPredictorSocFeature], data.end_soc_pct[i],
                  r.predicted_end_soc_pct[i]);
    csv += b;
    ++rows_by_split_cycle[predictor_split_name(r.split[i])][cycle];
    if (r.split[i] == PredictorSplit::kTest) test_rows_by_cycle[cycle].push_back(i);
  }
  const std::string predictions_path = join_path(report_dir, "predictions.csv");
  write_file_atomically(predictions_path, csv);
  std::string losses = "epoch,train_loss,validation_loss\n";
  for (size_t e = 0; e < r.train_loss.size(); ++e) {
    losses += std::to_string(e + 1) + "," + std::to_string(r.train_loss[e]) + "," +
              std::to_string(r.validation_loss[e]) + "\n";
  }
  write_file_atomically(join_path(report_dir, "loss.csv"), losses);

  // The parity plot (paper Figure 4), drawn by matplotlib when it is there.
  const std::string plot_path = join_path(report_dir, "parity.png");
  const std::string script = join_path(data_root(), kPlotScript);
  struct stat info {};
  std::string plot_note;
  if (::stat(kPython, &info) != 0) {
    plot_note = std::string("plot skipped: ") + kPython + " not found (predictions are in predictions.csv)";
  } else {
    const std::string command = std::string(kPython) + " " + shell_quote(script) + " " + shell_quote(predictions_path) +
                                " " + shell_quote(plot_path) + " 2>&1";
    const int status = std::system(command.c_str());
    if (status == 0) {
      plot_note = "parity plot: " + plot_path;
    } else {
      plot_note = "plot skipped: " + std::string(kPython) + " " + script + " failed (exit " +
                  std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                  "; matplotlib missing?); predictions are in predictions.csv";
    }
  }

  std::string md = "# EV-mode SOC forecaster: training report\n\n";
  md +=
      "Written by `phevsim predictor train`. Metrics are of the saved model file, evaluated through\n"
      "`SocPredictor::predict_end_soc_pct` (the real-time path). SOC in percent points.\n\n";
  md += "- dataset: `" + data_path + "` (" + std::to_string(data.rows()) + " rows)\n";
  md += "- model file: `" + model_path + "`\n";
  md += "- seed: " + std::to_string(options.seed) + "\n";
  std::string widths;
  for (int w : r.widths) widths += (widths.empty() ? "" : " → ") + std::to_string(w);
  md += "- network: " + widths + ", " + (options.tanh_activation ? "tanh" : "ReLU") +
        " hidden layers; inputs and target standardised on the training rows; the target is the SOC change "
        "(end − start), added back to the starting SOC\n";
  md += "- optimiser: Adam, learning rate " + fixed(options.learning_rate, 4) + " (halved after " +
        std::to_string(options.plateau_epochs) + " epochs without a better validation loss), batch " +
        std::to_string(options.batch_size) + ", early stopping after " + std::to_string(options.patience_epochs) +
        " epochs without improvement\n";
  md += "- epochs: " + std::to_string(r.epochs_run) + " run (maximum " + std::to_string(options.max_epochs) +
        "), best validation loss at epoch " + std::to_string(r.best_epoch) + "\n";
  md += "- training time: " + fixed(r.seconds, 1) + " s\n";
  std::string test;
  for (const auto& c : r.test_cycles) test += (test.empty() ? "" : ", ") + c;
  md += "- test cycles (every row of them held out of training and validation): " + test + "\n";
  md += "- validation: " + fixed(100 * options.validation_fraction, 0) +
        " % of the training cycles' simulation runs (whole runs)\n\n";
  md += "## Fit\n\n";
  md +=
      "R² of the end SOC is inflated by the starting SOC, which the model is given; R² of the SOC change\n"
      "(end − start) is the share of what had to be learned. MAE, RMSE and max are of the end SOC.\n\n";
  md += "| split | rows | R² end SOC | R² SOC change | MAE | RMSE | max abs error |\n|---|---|---|---|---|---|---|\n";
  md += metrics_row("train", r.train) + metrics_row("validation", r.validation) + metrics_row("test", r.test);
  md +=
      "\nPer test cycle:\n\n| cycle | rows | R² end SOC | R² SOC change | MAE | RMSE | max abs error |\n"
      "|---|---|---|---|---|---|---|\n";
  std::vector<double> start(data.rows());
  for (size_t i = 0; i < data.rows(); ++i) start[i] = data.inputs[i][kPredictorSocFeature];
  for (const auto& [cycle, rows] : test_rows_by_cycle) {
    std::vector<bool> mask(data.rows(), false);
    for (size_t i : rows) mask[i] = true;
    md += metrics_row(cycle.c_str(), predictor_fit_metrics(data.end_soc_pct, r.predicted_end_soc_pct, start, mask));
  }
  md += "\n## Rows per split and source cycle\n\n| split | cycle | rows |\n|---|---|---|\n";
  for (const auto& [split, cycles] : rows_by_split_cycle) {
    for (const auto& [cycle, n] : cycles) md += "| " + split + " | " + cycle + " | " + std::to_string(n) + " |\n";
  }
  md += "\n## Features (PredictorInput order)\n\n";
  for (int i = 0; i < kPredictorFeatureCount; ++i) {
    md += std::to_string(i + 1) + ". `" + predictor_feature_names()[i] + "`\n";
  }
  md += "\nTarget: `end_soc_pct`.\n\n## Figures\n\n" + plot_note + "\n\n![parity](parity.png)\n";
  write_file_atomically(join_path(report_dir, "report.md"), md);

  std::cout << "wrote " << model_path << " (" << widths << ", " << r.epochs_run << " epochs, best " << r.best_epoch
            << ", " << fixed(r.seconds, 1) << " s)\n";
  std::cout << "  train      R2 " << fixed(r.train.r2, 4) << "  MAE " << fixed(r.train.mae_pct, 3) << " % ("
            << r.train.rows << " rows)\n";
  std::cout << "  validation R2 " << fixed(r.validation.r2, 4) << "  MAE " << fixed(r.validation.mae_pct, 3) << " % ("
            << r.validation.rows << " rows)\n";
  std::cout << "  test       R2 " << fixed(r.test.r2, 4) << "  MAE " << fixed(r.test.mae_pct, 3) << " % ("
            << r.test.rows << " rows of " << test << ")\n";
  std::cout << "  report: " << join_path(report_dir, "report.md") << "\n  " << plot_note << "\n";
  return 0;
}

// `predictor evaluate CYCLE [options]`: the conditions as a scenario in memory.
bool parse_evaluate_args(const std::vector<std::string>& args, PredictorEvaluationRequest* out) {
  CLI::App app;
  std::string cycle;
  std::string vehicle = join_path(data_root(), "plant/data/vehicles/outlander_phev_20kwh.pbtxt");
  uint32_t repeat = 1;
  double soc_pct = 90, soh_pct = 100, ambient_C = 25, auxiliary_W = 0;
  app.add_option("cycle", cycle)->required();
  app.add_option("--repeat", repeat)->check(whole_number_in(1, 100));
  app.add_option("--soc", soc_pct);
  app.add_option("--soh", soh_pct);
  app.add_option("--ambient-C", ambient_C);
  app.add_option("--auxiliary-W", auxiliary_W);
  app.add_option("--vehicle", vehicle);
  app.add_option("--model", out->model_path);
  app.add_option("--every", out->sample_every_s)->check(positive_number_of("seconds"));
  if (!parse_command_line(app, args, "predictor evaluate", predictor_usage())) return false;
  config::ScenarioSpec& s = out->scenario;
  s.set_name("predictor_evaluate");
  s.set_vehicle_file(vehicle);
  if (names_cycle_file(cycle)) {
    s.mutable_cycle()->set_file(cycle);
  } else {
    s.mutable_cycle()->set_library(cycle);
  }
  s.mutable_cycle()->set_repeat(repeat);
  s.set_initial_soc_pct(soc_pct);
  s.set_initial_soh_pct(soh_pct);
  s.set_ambient_temperature_c(ambient_C);
  s.set_auxiliary_load_w(auxiliary_W);
  s.mutable_controller()->set_name("ev");
  // Ranges and files checked as a scenario file's are (paths against the working folder).
  validate_config("predictor evaluate", ".", &s);
  return true;
}

int evaluate_command(const std::vector<std::string>& args) {
  PredictorEvaluationRequest request;
  if (!parse_evaluate_args(args, &request)) return exit_code(ExitStatus::kOk);
  std::cout << predictor_evaluation_table(evaluate_predictor(request));
  return exit_code(ExitStatus::kOk);
}

}  // namespace

std::string predictor_usage() {
  return "usage: phevsim predictor dataset --out FILE.csv [options]\n"
         "       phevsim predictor train --data FILE.csv --out MODEL.pt --report DIR [options]\n"
         "       phevsim predictor evaluate CYCLE [options]\n"
         "\n"
         "The EV-mode SOC forecaster (docs/predictor.md).\n"
         "\n"
         "dataset: simulates EV-mode runs with the plant (library cycles cut and repeated,\n"
         "constant-speed and synthetic routes, synthetic hills; SOH, ambient, payload,\n"
         "auxiliary load and starting SOC drawn at random) and writes one row per route\n"
         "piece: the features, the SOC at its end, the source cycle.\n"
         "  --seed N              random seed (default 1); the same seed gives the same file\n"
         "  --segments N          simulation runs (default 3000)\n"
         "  --rows-per-segment N  rows read off each run (default 10)\n"
         "  --vehicle FILE        vehicle file (default plant/data/vehicles/outlander_phev_20kwh.pbtxt)\n"
         "  --threads N           runs simulated in parallel (default 2; same output)\n"
         "\n"
         "train: fits the MLP with libtorch, holding out whole cycles for the test set,\n"
         "writes the model and DIR/report.md, DIR/predictions.csv, DIR/loss.csv and\n"
         "DIR/parity.png (matplotlib through /usr/bin/python3; skipped when missing).\n"
         "  --seed N              random seed (default 1)\n"
         "  --test-cycles a,b     held-out source cycles (default artemis_rural,nedc)\n"
         "  --epochs N            maximum epochs (default 500; early stopping)\n"
         "  --hidden 64,64        hidden layer widths (default 64,64)\n"
         "  --activation NAME     tanh (default) or relu\n"
         "\n"
         "evaluate: drives CYCLE (a library name or a CSV file) in EV mode with the plant and\n"
         "compares the forecast of the end SOC made every --every seconds along the way with\n"
         "the SOC the plant reached (the route cut where the battery reached its floor).\n"
         "  --repeat N            the cycle N times (default 1)\n"
         "  --soc PCT             initial SOC (default 90)\n"
         "  --soh PCT             initial state of health (default 100)\n"
         "  --ambient-C C         ambient and battery temperature (default 25)\n"
         "  --auxiliary-W W       auxiliary load on top of the vehicle's (default 0)\n"
         "  --vehicle FILE        vehicle file (default the 20 kWh car)\n"
         "  --model FILE          forecaster model (default the shipped one)\n"
         "  --every S             seconds between forecasts (default 60)\n"
         "\n"
         "\n" +
         exit_status_lines({ExitStatus::kOk, ExitStatus::kConfig, ExitStatus::kInput, ExitStatus::kIo});
}

int run_predictor_command(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "-h" || args[0] == "--help") {
    std::cout << predictor_usage();
    return exit_code(args.empty() ? ExitStatus::kConfig : ExitStatus::kOk);
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "dataset") return dataset_command(rest);
  if (args[0] == "train") return train_command(rest);
  if (args[0] == "evaluate") return evaluate_command(rest);
  throw Error(ErrorCode::kConfig, "predictor: unknown command '" + args[0] +
                                      "' (allowed: dataset, train, evaluate); see 'phevsim predictor --help'");
}

}  // namespace phevsim
