#include "controller/training/soc_predictor_training.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>

#include "plant/common/csv.h"
#include "plant/common/error.h"

namespace phevsim {
namespace {

constexpr uint32_t kFnvOffset = 2166136261u;
constexpr uint32_t kFnvPrime = 16777619u;
// A feature whose spread in the training rows is below this is not scaled (e.g. no
// grade anywhere): its scale is 1 in its own unit.
constexpr double kMinFeatureScale = 1e-9;
constexpr int64_t kActivationRelu = 0, kActivationTanh = 1;
constexpr double kLearningRateDecay = 0.5;
// Rows per forward pass when evaluating (memory only; no effect on results).
constexpr int64_t kEvaluationBatch = 65536;

// Uniform integer in [0, n) from the generator: rejection-free multiply-shift is not
// exact, so use the modulo of a 64-bit draw (bias < n / 2^64, negligible).
uint64_t draw_below(std::mt19937_64& rng, uint64_t n) { return rng() % n; }

template <typename T>
void shuffle(std::vector<T>& v, std::mt19937_64& rng) {
  // Fisher-Yates with our own draws: std::shuffle's sequence is library-defined.
  for (size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[draw_below(rng, i)]);
}

struct Standardisation {
  std::vector<double> mean, scale;
};

Standardisation standardise_columns(const std::vector<std::vector<double>>& columns, const std::vector<size_t>& rows) {
  Standardisation s;
  for (const auto& column : columns) {
    double sum = 0;
    for (size_t r : rows) sum += column[r];
    const double mean = sum / static_cast<double>(rows.size());
    double sq = 0;
    for (size_t r : rows) sq += (column[r] - mean) * (column[r] - mean);
    const double sd = std::sqrt(sq / static_cast<double>(rows.size()));
    s.mean.push_back(mean);
    s.scale.push_back(sd > kMinFeatureScale ? sd : 1.0);
  }
  return s;
}

torch::Tensor to_tensor(const std::vector<double>& v) {
  return torch::from_blob(const_cast<double*>(v.data()), {static_cast<int64_t>(v.size())}, torch::kFloat64).clone();
}

}  // namespace

uint32_t predictor_cycle_id(const std::string& cycle_name) {
  uint32_t h = kFnvOffset;
  for (unsigned char c : cycle_name) {
    h ^= c;
    h *= kFnvPrime;
  }
  return h;
}

const char* predictor_split_name(PredictorSplit split) {
  switch (split) {
    case PredictorSplit::kTrain:
      return "train";
    case PredictorSplit::kValidation:
      return "validation";
    case PredictorSplit::kTest:
      return "test";
  }
  return "?";
}

PredictorDataset read_predictor_dataset(const std::string& path) {
  std::vector<std::string> numeric;
  for (const char* name : predictor_feature_names()) numeric.push_back(name);
  numeric.push_back("end_soc_pct");
  numeric.push_back("cycle_id");
  numeric.push_back("segment");
  const CsvTable table = read_csv(path, numeric);
  std::array<int, kPredictorFeatureCount> columns{};
  for (int i = 0; i < kPredictorFeatureCount; ++i) columns[i] = table.column(predictor_feature_names()[i]);
  const int target = table.column("end_soc_pct"), cycle = table.column("cycle_id"), segment = table.column("segment");
  PredictorDataset d;
  d.path = path;
  for (size_t r = 0; r < table.rows.size(); ++r) {
    const auto& row = table.rows[r];
    PredictorInput x{};
    for (int i = 0; i < kPredictorFeatureCount; ++i) x[i] = row[columns[i]];
    const double id = row[cycle];
    if (id < 0 || id > static_cast<double>(UINT32_MAX) || id != std::floor(id)) {
      throw Error(ErrorCode::kInput, path + ":" + std::to_string(table.line_numbers[r]) +
                                         ": cycle_id must be an integer 0 ... 4294967295");
    }
    d.inputs.push_back(x);
    d.end_soc_pct.push_back(row[target]);
    d.cycle_id.push_back(static_cast<uint32_t>(id));
    d.segment.push_back(static_cast<int64_t>(row[segment]));
  }
  return d;
}

PredictorFitMetrics predictor_fit_metrics(const std::vector<double>& simulated, const std::vector<double>& predicted,
                                          const std::vector<double>& start_soc, const std::vector<bool>& mask) {
  PredictorFitMetrics m;
  double sum = 0, sum_delta = 0;
  for (size_t i = 0; i < simulated.size(); ++i) {
    if (!mask[i]) continue;
    ++m.rows;
    sum += simulated[i];
    sum_delta += simulated[i] - start_soc[i];
  }
  if (m.rows < 2) return m;
  const double mean = sum / static_cast<double>(m.rows), mean_delta = sum_delta / static_cast<double>(m.rows);
  double ss_res = 0, ss_tot = 0, ss_tot_delta = 0, abs_sum = 0;
  for (size_t i = 0; i < simulated.size(); ++i) {
    if (!mask[i]) continue;
    const double e = predicted[i] - simulated[i];
    ss_res += e * e;
    ss_tot += (simulated[i] - mean) * (simulated[i] - mean);
    const double delta = simulated[i] - start_soc[i];
    ss_tot_delta += (delta - mean_delta) * (delta - mean_delta);
    abs_sum += std::fabs(e);
    m.max_abs_error_pct = std::max(m.max_abs_error_pct, std::fabs(e));
  }
  const double n = static_cast<double>(m.rows);
  m.r2 = ss_tot > 0 ? 1.0 - ss_res / ss_tot : 0.0;
  // The prediction error of the change equals that of the end SOC (same start).
  m.delta_r2 = ss_tot_delta > 0 ? 1.0 - ss_res / ss_tot_delta : 0.0;
  m.mae_pct = abs_sum / n;
  m.rmse_pct = std::sqrt(ss_res / n);
  return m;
}

PredictorTrainingResult train_soc_predictor(const PredictorDataset& data, const PredictorTrainingOptions& options,
                                            const std::string& model_path) {
  const auto started = std::chrono::steady_clock::now();
  const size_t n = data.rows();
  if (n == 0) throw Error(ErrorCode::kInput, data.path + ": no rows to train on");
  if (options.hidden_widths.empty() || options.max_epochs < 1 || options.batch_size < 1) {
    throw Error(ErrorCode::kInput, "predictor training: needs >= 1 hidden layer, >= 1 epoch, batch >= 1");
  }
  PredictorTrainingResult result;
  result.test_cycles = options.test_cycles;

  // --- Split: test cycles whole, validation as whole runs of the other cycles.
  std::set<uint32_t> test_ids;
  for (const auto& name : options.test_cycles) {
    const uint32_t id = predictor_cycle_id(name);
    if (std::find(data.cycle_id.begin(), data.cycle_id.end(), id) == data.cycle_id.end()) {
      throw Error(ErrorCode::kInput, data.path + ": test cycle '" + name + "' has no rows in the dataset");
    }
    test_ids.insert(id);
  }
  std::mt19937_64 rng(options.seed);
  std::vector<int64_t> segments;
  for (size_t i = 0; i < n; ++i) {
    if (!test_ids.count(data.cycle_id[i])) segments.push_back(data.segment[i]);
  }
  std::sort(segments.begin(), segments.end());
  segments.erase(std::unique(segments.begin(), segments.end()), segments.end());
  shuffle(segments, rng);
  const size_t validation_segments =
      segments.size() < 2
          ? 0
          : std::max<size_t>(1, static_cast<size_t>(
                                    std::llround(options.validation_fraction * static_cast<double>(segments.size()))));
  const std::set<int64_t> validation(segments.begin(), segments.begin() + validation_segments);
  result.split.resize(n);
  std::vector<size_t> train_rows, validation_rows;
  for (size_t i = 0; i < n; ++i) {
    if (test_ids.count(data.cycle_id[i])) {
      result.split[i] = PredictorSplit::kTest;
    } else if (validation.count(data.segment[i])) {
      result.split[i] = PredictorSplit::kValidation;
      validation_rows.push_back(i);
    } else {
      result.split[i] = PredictorSplit::kTrain;
      train_rows.push_back(i);
    }
  }
  if (train_rows.size() < 2) throw Error(ErrorCode::kInput, data.path + ": fewer than 2 training rows remain");

  // --- Standardisation from the training rows only. Target: SOC change (end - start).
  std::vector<std::vector<double>> columns(kPredictorFeatureCount, std::vector<double>(n));
  std::vector<double> start_soc(n), change(n);
  for (size_t i = 0; i < n; ++i) {
    for (int j = 0; j < kPredictorFeatureCount; ++j) columns[j][i] = data.inputs[i][j];
    start_soc[i] = data.inputs[i][kPredictorSocFeature];
    change[i] = data.end_soc_pct[i] - start_soc[i];
  }
  const Standardisation xs = standardise_columns(columns, train_rows);
  const Standardisation ys = standardise_columns({change}, train_rows);

  torch::manual_seed(options.seed);
  torch::set_num_threads(1);  // reproducible sums, and the machine is shared
  std::vector<double> x_flat(n * kPredictorFeatureCount), y_flat(n);
  for (size_t i = 0; i < n; ++i) {
    for (int j = 0; j < kPredictorFeatureCount; ++j) {
      x_flat[i * kPredictorFeatureCount + j] = (columns[j][i] - xs.mean[j]) / xs.scale[j];
    }
    y_flat[i] = (change[i] - ys.mean[0]) / ys.scale[0];
  }
  const torch::Tensor x_all =
      to_tensor(x_flat).view({static_cast<int64_t>(n), kPredictorFeatureCount}).to(torch::kFloat32);
  const torch::Tensor y_all = to_tensor(y_flat).view({static_cast<int64_t>(n), 1}).to(torch::kFloat32);
  const auto index_tensor = [](const std::vector<size_t>& rows) {
    std::vector<int64_t> v(rows.begin(), rows.end());
    return torch::from_blob(v.data(), {static_cast<int64_t>(v.size())}, torch::kInt64).clone();
  };
  const torch::Tensor x_train = x_all.index_select(0, index_tensor(train_rows));
  const torch::Tensor y_train = y_all.index_select(0, index_tensor(train_rows));
  const bool has_validation = !validation_rows.empty();
  const torch::Tensor x_val = has_validation ? x_all.index_select(0, index_tensor(validation_rows)) : x_train;
  const torch::Tensor y_val = has_validation ? y_all.index_select(0, index_tensor(validation_rows)) : y_train;

  // --- The network.
  torch::nn::Sequential net;
  std::vector<torch::nn::Linear> linears;
  int width = kPredictorFeatureCount;
  result.widths.push_back(width);
  for (int hidden : options.hidden_widths) {
    linears.push_back(torch::nn::Linear(width, hidden));
    net->push_back(linears.back());
    if (options.tanh_activation)
      net->push_back(torch::nn::Tanh());
    else
      net->push_back(torch::nn::ReLU());
    width = hidden;
    result.widths.push_back(width);
  }
  linears.push_back(torch::nn::Linear(width, 1));
  net->push_back(linears.back());
  result.widths.push_back(1);

  double learning_rate = options.learning_rate;
  torch::optim::Adam optimizer(net->parameters(), torch::optim::AdamOptions(learning_rate));
  const auto evaluate_loss = [&](const torch::Tensor& x, const torch::Tensor& y) {
    torch::NoGradGuard no_grad;
    net->eval();
    double sum = 0;
    for (int64_t b = 0; b < x.size(0); b += kEvaluationBatch) {
      const int64_t e = std::min<int64_t>(x.size(0), b + kEvaluationBatch);
      sum += torch::mse_loss(net->forward(x.slice(0, b, e)), y.slice(0, b, e), torch::Reduction::Sum).item<double>();
    }
    return sum / static_cast<double>(x.size(0));
  };
  std::vector<torch::Tensor> best;
  const auto snapshot = [&]() {
    best.clear();
    for (const auto& p : net->parameters()) best.push_back(p.detach().clone());
  };
  snapshot();
  double best_loss = evaluate_loss(x_val, y_val);
  int since_best = 0, since_decay = 0;
  std::vector<size_t> order(train_rows.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  for (int epoch = 1; epoch <= options.max_epochs; ++epoch) {
    net->train();
    shuffle(order, rng);
    std::vector<int64_t> perm(order.begin(), order.end());
    const torch::Tensor perm_t = torch::from_blob(perm.data(), {static_cast<int64_t>(perm.size())}, torch::kInt64);
    const torch::Tensor xe = x_train.index_select(0, perm_t), ye = y_train.index_select(0, perm_t);
    double sum = 0;
    for (int64_t b = 0; b < xe.size(0); b += options.batch_size) {
      const int64_t e = std::min<int64_t>(xe.size(0), b + options.batch_size);
      optimizer.zero_grad();
      const torch::Tensor loss = torch::mse_loss(net->forward(xe.slice(0, b, e)), ye.slice(0, b, e));
      loss.backward();
      optimizer.step();
      sum += loss.item<double>() * static_cast<double>(e - b);
    }
    result.train_loss.push_back(sum / static_cast<double>(xe.size(0)));
    const double val_loss = evaluate_loss(x_val, y_val);
    result.validation_loss.push_back(val_loss);
    result.epochs_run = epoch;
    if (val_loss < best_loss) {
      best_loss = val_loss;
      result.best_epoch = epoch;
      snapshot();
      since_best = since_decay = 0;
    } else {
      ++since_best;
      ++since_decay;
    }
    if (since_best >= options.patience_epochs) break;
    if (since_decay >= options.plateau_epochs && learning_rate > options.min_learning_rate) {
      learning_rate = std::max(options.min_learning_rate, learning_rate * kLearningRateDecay);
      for (auto& group : optimizer.param_groups())
        static_cast<torch::optim::AdamOptions&>(group.options()).lr(learning_rate);
      since_decay = 0;
    }
  }
  {
    torch::NoGradGuard no_grad;
    auto params = net->parameters();
    for (size_t i = 0; i < params.size(); ++i) params[i].copy_(best[i]);
  }

  // --- The model file, in double.
  const torch::Tensor mean_t = to_tensor(xs.mean), scale_t = to_tensor(xs.scale);
  const torch::Tensor target_t = to_tensor({ys.mean[0], ys.scale[0]});
  torch::serialize::OutputArchive archive;
  std::vector<int64_t> format = {kSocPredictorFormatVersion, kPredictorFeatureCount,
                                 static_cast<int64_t>(linears.size()),
                                 options.tanh_activation ? kActivationTanh : kActivationRelu, kPredictorSocFeature};
  archive.write("format",
                torch::from_blob(format.data(), {static_cast<int64_t>(format.size())}, torch::kInt64).clone());
  archive.write("input_mean", mean_t);
  archive.write("input_scale", scale_t);
  archive.write("target_mean_scale", target_t);
  for (size_t l = 0; l < linears.size(); ++l) {
    archive.write("layer" + std::to_string(l) + ".weight",
                  linears[l]->weight.detach().to(torch::kFloat64).contiguous());
    archive.write("layer" + std::to_string(l) + ".bias", linears[l]->bias.detach().to(torch::kFloat64).contiguous());
  }
  // Probe: the first training row, predicted by libtorch in double.
  const std::vector<double> probe(data.inputs[train_rows.front()].begin(), data.inputs[train_rows.front()].end());
  const torch::Tensor probe_t = to_tensor(probe);
  double probe_pct = 0;
  {
    torch::NoGradGuard no_grad;
    net->eval();
    net->to(torch::kFloat64);
    const torch::Tensor out = net->forward(((probe_t - mean_t) / scale_t).unsqueeze(0));
    probe_pct = out.item<double>() * ys.scale[0] + ys.mean[0] + probe[kPredictorSocFeature];
  }
  archive.write("probe_input", probe_t);
  archive.write("probe_output", to_tensor({probe_pct}));
  const std::string temporary = model_path + ".tmp";
  try {
    archive.save_to(temporary);
  } catch (const c10::Error& e) {
    throw Error(ErrorCode::kIo, model_path + ": cannot write the model file (" + e.what_without_backtrace() + ")");
  }
  if (std::rename(temporary.c_str(), model_path.c_str()) != 0) {
    std::remove(temporary.c_str());
    throw Error(ErrorCode::kIo, model_path + ": cannot write the model file (rename failed)");
  }

  // --- Evaluate what was saved, through the real-time path.
  const SocPredictor predictor = SocPredictor::load(model_path);
  result.predicted_end_soc_pct.resize(n);
  for (size_t i = 0; i < n; ++i) result.predicted_end_soc_pct[i] = predictor.predict_end_soc_pct(data.inputs[i]);
  const auto metrics = [&](PredictorSplit s) {
    std::vector<bool> mask(n);
    for (size_t i = 0; i < n; ++i) mask[i] = result.split[i] == s;
    return predictor_fit_metrics(data.end_soc_pct, result.predicted_end_soc_pct, start_soc, mask);
  };
  result.train = metrics(PredictorSplit::kTrain);
  result.validation = metrics(PredictorSplit::kValidation);
  result.test = metrics(PredictorSplit::kTest);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return result;
}

}  // namespace phevsim
