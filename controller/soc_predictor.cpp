// The EV-mode SOC forecaster: route features by prefix sums, and the MLP read through
// libtorch at load and evaluated with plain loops afterwards.
#include "controller/soc_predictor.h"

#include <sys/stat.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "plant/common/data_root.h"
#include "plant/common/error.h"
#include "plant/common/units.h"
#include "plant/cycles/drive_cycle.h"

namespace phevsim {
namespace {

// Agreement required between the plain forward pass and libtorch's, relative to
// max(1 SOC point, |value|): both run in double, so only summation order differs.
constexpr double kForwardRelativeTolerance = 1e-5;
// Layout of the "format" tensor of a model file.
constexpr int kFormatVersion = 0, kFormatFeatures = 1, kFormatLayers = 2, kFormatActivation = 3, kFormatResidual = 4,
              kFormatFields = 5;
constexpr int64_t kActivationRelu = 0, kActivationTanh = 1;

int floor_log2(uint64_t n) { return 63 - __builtin_clzll(n); }

std::string first_line(const std::string& text) {
  const size_t end = text.find('\n');
  return end == std::string::npos ? text : text.substr(0, end);
}

// A relative check on SOC values (percent).
bool close_soc(double a, double b) {
  return std::fabs(a - b) <= kForwardRelativeTolerance * std::max(1.0, std::fabs(b));
}

}  // namespace

PredictorInput predictor_input(const RouteFeatures& r, const StateFeatures& s) {
  return PredictorInput{r.distance_m,
                        r.duration_s,
                        r.mean_speed_mps,
                        r.max_speed_mps,
                        r.stops,
                        r.stop_time_s,
                        r.positive_kinetic_energy_m_per_s2,
                        r.rms_acceleration_mps2,
                        r.elevation_gain_m,
                        r.elevation_loss_m,
                        s.soc_pct,
                        s.soh_pct,
                        s.battery_temperature_C,
                        s.ambient_temperature_C,
                        s.payload_kg,
                        s.auxiliary_load_W};
}

const std::array<const char*, kPredictorFeatureCount>& predictor_feature_names() {
  static const std::array<const char*, kPredictorFeatureCount> names = {"distance_m",
                                                                        "duration_s",
                                                                        "mean_speed_mps",
                                                                        "max_speed_mps",
                                                                        "stops",
                                                                        "stop_time_s",
                                                                        "positive_kinetic_energy_m_per_s2",
                                                                        "rms_acceleration_mps2",
                                                                        "elevation_gain_m",
                                                                        "elevation_loss_m",
                                                                        "soc_pct",
                                                                        "soh_pct",
                                                                        "battery_temperature_C",
                                                                        "ambient_temperature_C",
                                                                        "payload_kg",
                                                                        "auxiliary_load_W"};
  return names;
}

// ---------------------------------------------------------------- RouteFeatureIndex

RouteFeatureIndex::RouteFeatureIndex(const SampledCycle& cycle) {
  const size_t n = cycle.speed_mps.size();
  if (n < 2 || cycle.grade_frac.size() != n || cycle.distance_m.size() != n || cycle.step_ns == 0) {
    throw Error(ErrorCode::kInput, "route features of cycle '" + cycle.name +
                                       "': needs at least 2 samples of speed, grade and distance and a step > 0");
  }
  dt_s_ = static_cast<double>(cycle.step_ns) / units::kNanosecondsPerSecond;
  speed_mps_ = cycle.speed_mps;
  distance_m_ = cycle.distance_m;
  pke_.assign(n, 0.0);
  accel_sq_.assign(n, 0.0);
  stop_time_s_.assign(n, 0.0);
  stops_.assign(n, 0.0);
  gain_m_.assign(n, 0.0);
  loss_m_.assign(n, 0.0);
  for (size_t k = 1; k < n; ++k) {
    // Interval k-1 -> k.
    const double v0 = cycle.speed_mps[k - 1], v1 = cycle.speed_mps[k];
    pke_[k] = pke_[k - 1] + std::max(0.0, 0.5 * (v1 * v1 - v0 * v0));
    const double a_mps2 = (v1 - v0) / dt_s_;
    accel_sq_[k] = accel_sq_[k - 1] + a_mps2 * a_mps2;
    stop_time_s_[k] = stop_time_s_[k - 1] + (is_standing(v0) ? dt_s_ : 0.0);
    stops_[k] = stops_[k - 1] + (!is_standing(v0) && is_standing(v1) ? 1.0 : 0.0);
    const double rise_m = cycle.grade_frac[k] * (cycle.distance_m[k] - cycle.distance_m[k - 1]);
    gain_m_[k] = gain_m_[k - 1] + std::max(0.0, rise_m);
    loss_m_[k] = loss_m_[k - 1] + std::max(0.0, -rise_m);
  }
  // max_table_[j][i] = max of speed over samples [i, i + 2^j).
  const int levels = floor_log2(n) + 1;
  max_table_.resize(levels);
  max_table_[0] = speed_mps_;
  for (int j = 1; j < levels; ++j) {
    const size_t half = size_t{1} << (j - 1);
    const size_t count = n - (size_t{1} << j) + 1;
    max_table_[j].resize(count);
    for (size_t i = 0; i < count; ++i) max_table_[j][i] = std::max(max_table_[j - 1][i], max_table_[j - 1][i + half]);
  }
}

RouteFeatures RouteFeatureIndex::features(uint64_t from_step, uint64_t to_step) const {
  const uint64_t to = std::min(to_step, steps());
  const uint64_t from = std::min(from_step, to);
  RouteFeatures f;
  f.distance_m = distance_m_[to] - distance_m_[from];
  f.duration_s = static_cast<double>(to - from) * dt_s_;
  f.mean_speed_mps = f.duration_s > 0.0 ? f.distance_m / f.duration_s : 0.0;
  const int level = floor_log2(to - from + 1);
  f.max_speed_mps = std::max(max_table_[level][from], max_table_[level][to + 1 - (uint64_t{1} << level)]);
  f.stops = stops_[to] - stops_[from];
  f.stop_time_s = stop_time_s_[to] - stop_time_s_[from];
  f.positive_kinetic_energy_m_per_s2 = f.distance_m > 0.0 ? (pke_[to] - pke_[from]) / f.distance_m : 0.0;
  f.rms_acceleration_mps2 =
      to > from ? std::sqrt(std::max(0.0, accel_sq_[to] - accel_sq_[from]) / static_cast<double>(to - from)) : 0.0;
  f.elevation_gain_m = gain_m_[to] - gain_m_[from];
  f.elevation_loss_m = loss_m_[to] - loss_m_[from];
  return f;
}

// ---------------------------------------------------------------- SocPredictor

std::string default_soc_predictor_path() { return join_path(data_root(), kDefaultSocPredictorPath); }

std::vector<int> SocPredictor::layer_widths() const {
  std::vector<int> widths;
  if (layers_.empty()) return widths;
  widths.push_back(layers_.front().in);
  for (const auto& l : layers_) widths.push_back(l.out);
  return widths;
}

double SocPredictor::predict_end_soc_pct(const PredictorInput& x) const {
  double* in = buffer_a_.data();
  double* out = buffer_b_.data();
  for (int i = 0; i < kPredictorFeatureCount; ++i) in[i] = (x[i] - mean_[i]) / scale_[i];
  const size_t last = layers_.size() - 1;
  for (size_t l = 0; l < layers_.size(); ++l) {
    const Layer& layer = layers_[l];
    const double* w = layer.weight.data();
    for (int o = 0; o < layer.out; ++o) {
      double sum = layer.bias[o];
      const double* row = w + static_cast<size_t>(o) * layer.in;
      for (int i = 0; i < layer.in; ++i) sum += row[i] * in[i];
      if (l != last) sum = tanh_activation_ ? std::tanh(sum) : std::max(0.0, sum);
      out[o] = sum;
    }
    std::swap(in, out);
  }
  const double y = in[0] * target_scale_ + target_mean_;
  return residual_feature_ >= 0 ? y + x[residual_feature_] : y;
}

namespace {

// The same network evaluated by libtorch from the file's tensors (double).
double torch_forward_soc_pct(const std::vector<torch::Tensor>& weights, const std::vector<torch::Tensor>& biases,
                             const torch::Tensor& mean, const torch::Tensor& scale, const torch::Tensor& target,
                             bool tanh_activation, int residual, const torch::Tensor& x) {
  torch::NoGradGuard no_grad;
  torch::Tensor h = ((x - mean) / scale).unsqueeze(0);
  for (size_t l = 0; l < weights.size(); ++l) {
    h = torch::nn::functional::linear(h, weights[l], biases[l]);
    if (l + 1 < weights.size()) h = tanh_activation ? torch::tanh(h) : torch::relu(h);
  }
  const auto t = target.accessor<double, 1>();
  double y = h.item<double>() * t[1] + t[0];
  if (residual >= 0) y += x[residual].item<double>();
  return y;
}

}  // namespace

SocPredictor SocPredictor::load(const std::string& path) {
  const std::string what = path + ": SOC predictor model file: ";
  {
    struct stat info {};
    std::ifstream probe(path, std::ios::binary);
    if (::stat(path.c_str(), &info) != 0 || !S_ISREG(info.st_mode) || !probe) {
      throw Error(ErrorCode::kInput, what +
                                         "cannot open it (missing or unreadable); train one with "
                                         "`phevsim predictor train` or use " +
                                         kDefaultSocPredictorPath);
    }
  }
  SocPredictor p;
  std::vector<torch::Tensor> weights, biases;
  torch::Tensor mean, scale, target, probe_input, probe_output;
  int64_t activation = 0;
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    const auto read = [&](const std::string& key) {
      torch::Tensor t;
      archive.read(key, t);
      return t.to(torch::kFloat64).contiguous();
    };
    torch::Tensor format;
    archive.read("format", format);
    format = format.to(torch::kInt64).contiguous();
    if (format.dim() != 1 || format.numel() != kFormatFields) {
      throw Error(ErrorCode::kInput, what + "its 'format' tensor has " + std::to_string(format.numel()) +
                                         " values, expected " + std::to_string(kFormatFields));
    }
    const auto f = format.accessor<int64_t, 1>();
    if (f[kFormatVersion] != kSocPredictorFormatVersion) {
      throw Error(ErrorCode::kInput, what + "format version " + std::to_string(f[kFormatVersion]) +
                                         ", this program reads version " + std::to_string(kSocPredictorFormatVersion) +
                                         " (retrain the model)");
    }
    if (f[kFormatFeatures] != kPredictorFeatureCount) {
      throw Error(ErrorCode::kInput, what + "made for " + std::to_string(f[kFormatFeatures]) +
                                         " input features, this program has " + std::to_string(kPredictorFeatureCount));
    }
    const int64_t layers = f[kFormatLayers];
    activation = f[kFormatActivation];
    if (layers < 1 || layers > 16 || (activation != kActivationRelu && activation != kActivationTanh) ||
        f[kFormatResidual] < -1 || f[kFormatResidual] >= kPredictorFeatureCount) {
      throw Error(ErrorCode::kInput, what + "invalid layer count, activation or residual feature in 'format'");
    }
    p.tanh_activation_ = activation == kActivationTanh;
    p.residual_feature_ = static_cast<int>(f[kFormatResidual]);
    mean = read("input_mean");
    scale = read("input_scale");
    target = read("target_mean_scale");
    probe_input = read("probe_input");
    probe_output = read("probe_output");
    for (int64_t l = 0; l < layers; ++l) {
      weights.push_back(read("layer" + std::to_string(l) + ".weight"));
      biases.push_back(read("layer" + std::to_string(l) + ".bias"));
    }
  } catch (const Error&) {
    throw;
  } catch (const c10::Error& e) {
    throw Error(ErrorCode::kInput,
                what + "not a readable model (libtorch: " + first_line(e.what_without_backtrace()) + ")");
  } catch (const std::exception& e) {
    throw Error(ErrorCode::kInput, what + "not a readable model (" + first_line(e.what()) + ")");
  }

  const auto expect_vector = [&](const torch::Tensor& t, int64_t n, const char* name) {
    if (t.dim() != 1 || t.size(0) != n) {
      throw Error(ErrorCode::kInput,
                  what + "tensor '" + name + "' has the wrong shape, expected [" + std::to_string(n) + "]");
    }
    if (!torch::isfinite(t).all().item<bool>()) {
      throw Error(ErrorCode::kInput, what + "tensor '" + name + "' holds a NaN or infinite value");
    }
  };
  expect_vector(mean, kPredictorFeatureCount, "input_mean");
  expect_vector(scale, kPredictorFeatureCount, "input_scale");
  expect_vector(target, 2, "target_mean_scale");
  expect_vector(probe_input, kPredictorFeatureCount, "probe_input");
  expect_vector(probe_output, 1, "probe_output");
  if (!(scale > 0).all().item<bool>() || !(target[1].item<double>() > 0)) {
    throw Error(ErrorCode::kInput, what + "standardisation scales must be > 0");
  }
  int64_t width = kPredictorFeatureCount, widest = kPredictorFeatureCount;
  for (size_t l = 0; l < weights.size(); ++l) {
    const std::string name = "layer" + std::to_string(l);
    const auto& w = weights[l];
    if (w.dim() != 2 || w.size(1) != width || w.size(0) < 1) {
      throw Error(ErrorCode::kInput, what + "tensor '" + name + ".weight' has the wrong shape (expected [N, " +
                                         std::to_string(width) + "])");
    }
    expect_vector(biases[l], w.size(0), (name + ".bias").c_str());
    if (!torch::isfinite(w).all().item<bool>()) {
      throw Error(ErrorCode::kInput, what + "tensor '" + name + ".weight' holds a NaN or infinite value");
    }
    width = w.size(0);
    widest = std::max(widest, width);
  }
  if (width != 1) throw Error(ErrorCode::kInput, what + "the last layer must have 1 output");

  for (int i = 0; i < kPredictorFeatureCount; ++i) {
    p.mean_[i] = mean[i].item<double>();
    p.scale_[i] = scale[i].item<double>();
  }
  p.target_mean_ = target[0].item<double>();
  p.target_scale_ = target[1].item<double>();
  for (size_t l = 0; l < weights.size(); ++l) {
    Layer layer;
    layer.out = static_cast<int>(weights[l].size(0));
    layer.in = static_cast<int>(weights[l].size(1));
    const double* w = weights[l].data_ptr<double>();
    const double* b = biases[l].data_ptr<double>();
    layer.weight.assign(w, w + weights[l].numel());
    layer.bias.assign(b, b + biases[l].numel());
    p.layers_.push_back(std::move(layer));
  }
  p.buffer_a_.assign(widest, 0.0);
  p.buffer_b_.assign(widest, 0.0);

  // The plain pass must be the network libtorch evaluates, and the one that was saved.
  const torch::Tensor probes[] = {probe_input, mean, mean + 2.0 * scale};
  for (const auto& x : probes) {
    PredictorInput input{};
    for (int i = 0; i < kPredictorFeatureCount; ++i) input[i] = x[i].item<double>();
    const double plain = p.predict_end_soc_pct(input);
    const double reference =
        torch_forward_soc_pct(weights, biases, mean, scale, target, p.tanh_activation_, p.residual_feature_, x);
    if (!std::isfinite(plain) || !close_soc(plain, reference)) {
      char buffer[160];
      std::snprintf(buffer, sizeof buffer, "plain forward pass %.9g %% differs from libtorch's %.9g %%", plain,
                    reference);
      throw Error(ErrorCode::kInput, what + buffer);
    }
  }
  PredictorInput saved{};
  for (int i = 0; i < kPredictorFeatureCount; ++i) saved[i] = probe_input[i].item<double>();
  const double saved_pct = probe_output[0].item<double>();
  if (!close_soc(p.predict_end_soc_pct(saved), saved_pct)) {
    throw Error(ErrorCode::kInput, what +
                                       "its prediction on the stored probe input differs from the one stored "
                                       "at training (corrupt weights)");
  }
  return p;
}

}  // namespace phevsim
