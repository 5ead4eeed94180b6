#include "vikd/learning/displacement_network.h"

#include <glog/logging.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <system_error>

#include "vikd/core/error.h"
#include "vikd/learning/onnx_signature.h"

namespace vikd {
namespace {

constexpr char kInputName[] = "imu";
constexpr char kDisplacementName[] = "displacement";
constexpr char kLogSigmaName[] = "log_sigma";
constexpr char kModeLogitName[] = "mode_logit";
constexpr int kOnnxFloat = 1;
const std::vector<std::string>& ExpectedChannels() {
  static const std::vector<std::string> channels = {"wx", "wy", "wz", "ax", "ay", "az"};
  return channels;
}

int LineOf(const YAML::Node& node) { return node.Mark().is_null() ? 0 : node.Mark().line + 1; }

YAML::Node Required(const YAML::Node& root, const std::string& path, const std::string& key) {
  const YAML::Node node = root[key];
  if (!node) throw InputError(path, 0, key, "required field is missing");
  return node;
}

template <typename T>
T As(const YAML::Node& node, const std::string& path, const std::string& key,
     const std::string& expected) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(path, LineOf(node), key, "expected " + expected);
  }
}

// Checks a declared tensor against {batch, dims...}: batch dynamic, element type float.
void CheckTensor(const std::string& path, const OnnxTensorInfo* t, const std::string& kind,
                 const std::string& name, const std::vector<int64_t>& dims) {
  if (t == nullptr) {
    throw InputError(path, 0, "",
                     "the model has no " + kind + " named '" + name + "' (expected " + kind + " '" +
                         name + "' " + ShapeToString(dims) + ")");
  }
  if (t->elem_type != kOnnxFloat) {
    throw InputError(path, 0, "",
                     kind + " '" + name + "' has element type " + std::to_string(t->elem_type) +
                         ", expected float32 (1)");
  }
  bool ok = t->shape.size() == dims.size() && t->shape[0] < 0;
  for (size_t i = 1; ok && i < dims.size(); ++i) ok = t->shape[i] == dims[i];
  if (!ok) {
    throw InputError(path, 0, "",
                     kind + " '" + name + "' has shape " + ShapeToString(t->shape) + ", expected " +
                         ShapeToString(dims) + " with a dynamic batch dimension");
  }
}

}  // namespace

bool DisplacementNetworkOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& what) {
    if (why != nullptr) *why = what;
    return false;
  };
  if (model_path.empty()) return fail("model_path is empty");
  if (!use_model_clamp && !(std::isfinite(log_sigma_min) && std::isfinite(log_sigma_max) &&
                            log_sigma_min < log_sigma_max)) {
    return fail("log_sigma_min < log_sigma_max must hold and both be finite");
  }
  if (num_threads < 0) return fail("num_threads must be >= 0");
  return true;
}

namespace {

// The optional fields of model.yaml: calibrations, context, modes, architecture.
void ReadOptionalModelFields(const YAML::Node& root, const std::string& path,
                             DisplacementModelInfo* info) {
  if (const YAML::Node context = root["context_s"]; context) {
    info->context_s = As<double>(context, path, "context_s", "a number");
    const double columns = info->context_s * info->rate_hz;
    if (!(std::isfinite(info->context_s) && info->context_s >= 0.0) ||
        std::abs(columns - std::round(columns)) > 1e-6 * (1.0 + columns)) {
      throw InputError(path, LineOf(context), "context_s",
                       "expected a number >= 0 that is a whole number of samples at rate_hz");
    }
  }
  if (const YAML::Node scale = root["sigma_scale"]; scale) {
    const auto v = As<std::vector<double>>(scale, path, "sigma_scale", "[sx, sy, sz]");
    if (v.size() != 3 ||
        !std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x) && x > 0.0; })) {
      throw InputError(path, LineOf(scale), "sigma_scale",
                       "expected [sx, sy, sz], three finite values > 0");
    }
    info->sigma_scale = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (const YAML::Node offset = root["displacement_offset_m"]; offset) {
    const auto v = As<std::vector<double>>(offset, path, "displacement_offset_m", "[x, y, z]");
    if (v.size() != 3 || !std::all_of(v.begin(), v.end(), [](double x) {
          return std::isfinite(x) && std::abs(x) < 1.0;
        })) {
      throw InputError(path, LineOf(offset), "displacement_offset_m",
                       "expected [x, y, z], three finite values below 1 m in magnitude");
    }
    info->displacement_offset_m = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (const YAML::Node tau = root["error_correlation_s"]; tau) {
    const auto v = As<std::vector<double>>(tau, path, "error_correlation_s", "[x, y, z]");
    if (v.size() != 3 ||
        !std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x) && x >= 0.0; })) {
      throw InputError(path, LineOf(tau), "error_correlation_s",
                       "expected [x, y, z], three finite values >= 0 (seconds)");
    }
    info->error_correlation_s = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (const YAML::Node modes = root["modes"]; modes) {
    info->modes = As<int>(modes, path, "modes", "an integer");
    if (info->modes < 1 || info->modes > 16) {
      throw InputError(path, LineOf(modes), "modes", "expected an integer in [1, 16]");
    }
  }
  if (const YAML::Node arch = root["architecture"]; arch && arch.IsMap()) {
    if (arch["width"]) info->width = As<int>(arch["width"], path, "architecture.width", "an int");
    if (arch["parameters"]) {
      info->parameters =
          As<int64_t>(arch["parameters"], path, "architecture.parameters", "an integer");
    }
  }
}

}  // namespace

DisplacementModelInfo ReadDisplacementModelYaml(const std::string& path) {
  std::error_code ec;  // a path the OS refuses (too long) is a missing file, not an exception
  if (!std::filesystem::exists(path, ec)) {
    throw InputError(path, 0, "", "model.yaml not found (it must sit beside the ONNX model)");
  }
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.is_null() ? 0 : e.mark.line + 1, "", e.msg);
  }
  if (!root.IsMap()) throw InputError(path, 0, "", "expected a YAML mapping");
  DisplacementModelInfo info;
  info.config_path = path;
  const std::string format =
      As<std::string>(Required(root, path, "format"), path, "format", "a string");
  if (format != "vikd-displacement-model") {
    throw InputError(path, LineOf(root["format"]), "format",
                     "expected 'vikd-displacement-model', got '" + format + "'");
  }
  info.window_s = As<double>(Required(root, path, "window_s"), path, "window_s", "a number");
  info.rate_hz = As<double>(Required(root, path, "rate_hz"), path, "rate_hz", "a number");
  info.samples = As<int>(Required(root, path, "samples"), path, "samples", "an integer");
  if (!(std::isfinite(info.window_s) && info.window_s > 0)) {
    throw InputError(path, LineOf(root["window_s"]), "window_s", "expected a number > 0");
  }
  if (!(std::isfinite(info.rate_hz) && info.rate_hz > 0)) {
    throw InputError(path, LineOf(root["rate_hz"]), "rate_hz", "expected a number > 0");
  }
  if (info.samples < 2) {
    throw InputError(path, LineOf(root["samples"]), "samples", "expected an integer >= 2");
  }
  if (std::abs(info.window_s * info.rate_hz - info.samples) > 1e-6 * info.samples) {
    throw InputError(
        path, LineOf(root["samples"]), "samples",
        "expected window_s * rate_hz = " + std::to_string(info.window_s * info.rate_hz) + ", got " +
            std::to_string(info.samples));
  }
  info.frame = As<std::string>(Required(root, path, "frame"), path, "frame", "a string");
  if (info.frame.rfind("heading", 0) != 0) {
    throw InputError(path, LineOf(root["frame"]), "frame",
                     "expected the heading frame ('heading ...'), got '" + info.frame + "'");
  }
  const YAML::Node channels = Required(root, path, "channels");
  info.channels = As<std::vector<std::string>>(channels, path, "channels", "a list of names");
  if (info.channels != ExpectedChannels()) {
    throw InputError(path, LineOf(channels), "channels",
                     "expected [wx, wy, wz, ax, ay, az] (the order the library builds)");
  }
  const YAML::Node clamp = Required(root, path, "log_sigma_clamp");
  const auto range = As<std::vector<double>>(clamp, path, "log_sigma_clamp", "[min, max]");
  if (range.size() != 2 || !std::isfinite(range[0]) || !std::isfinite(range[1]) ||
      !(range[0] < range[1])) {
    throw InputError(path, LineOf(clamp), "log_sigma_clamp",
                     "expected [min, max] with finite min < max");
  }
  info.log_sigma_min = range[0];
  info.log_sigma_max = range[1];
  ReadOptionalModelFields(root, path, &info);
  return info;
}

struct DisplacementNetwork::Impl {
  DisplacementModelInfo info;
  double log_sigma_min = -6.0;
  double log_sigma_max = 1.0;
  cv::dnn::Net net;
  std::vector<std::string> output_names = {kDisplacementName, kLogSigmaName};
  std::vector<int> output_columns;  // 3K, 3K (and K)
  std::vector<cv::Mat> outputs;

  void SetModes(int modes) {
    output_columns = {3 * modes, 3 * modes};
    if (modes > 1) {
      output_names.push_back(kModeLogitName);
      output_columns.push_back(modes);
    }
  }

  // Runs the net; returns an empty string on success, else what is wrong with the outputs.
  std::string Run(const float* input, int batch) {
    const int dims[3] = {batch, 6, info.input_samples()};
    const cv::Mat blob(3, dims, CV_32F, const_cast<float*>(input));
    net.setInput(blob, kInputName);
    net.forward(outputs, output_names);
    if (outputs.size() != output_names.size()) {
      return "expected " + std::to_string(output_names.size()) + " outputs";
    }
    for (size_t k = 0; k < outputs.size(); ++k) {
      const cv::Mat& o = outputs[k];
      const int columns = output_columns[k];
      if (o.type() != CV_32F || o.dims != 2 || o.size[0] != batch || o.size[1] != columns) {
        std::string shape = "[";
        for (int d = 0; d < o.dims; ++d) shape += (d ? "," : "") + std::to_string(o.size[d]);
        return "output '" + output_names[k] + "' has shape " + shape + "], expected [" +
               std::to_string(batch) + "," + std::to_string(columns) + "]";
      }
    }
    return "";
  }
};

DisplacementNetwork::DisplacementNetwork(const DisplacementNetworkOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("DisplacementNetworkOptions", 0, "", why);
  namespace fs = std::filesystem;
  const std::string& model = options.model_path;
  std::error_code ec;  // a path the OS refuses (too long) is a missing file, not an exception
  if (!fs::exists(model, ec)) throw InputError(model, 0, "", "ONNX model file not found");
  std::string config = options.config_path;
  if (config.empty()) {
    const fs::path stem_yaml = fs::path(model).replace_extension(".yaml");
    config = fs::exists(stem_yaml, ec) ? stem_yaml.string()
                                       : (fs::path(model).parent_path() / "model.yaml").string();
  }
  Impl& m = *impl_;
  m.info = ReadDisplacementModelYaml(config);
  m.info.model_path = model;
  m.log_sigma_min = options.use_model_clamp ? m.info.log_sigma_min : options.log_sigma_min;
  m.log_sigma_max = options.use_model_clamp ? m.info.log_sigma_max : options.log_sigma_max;

  // Declared signature, checked against model.yaml.
  const OnnxSignature signature = ReadOnnxSignature(model);
  const OnnxTensorInfo* input = signature.FindInput(kInputName);
  if (input != nullptr && input->shape.size() == 3 && input->shape[2] > 0 &&
      input->shape[2] != m.info.input_samples()) {
    throw InputError(
        model, 0, "",
        "input 'imu' has " + std::to_string(input->shape[2]) + " samples but " + config +
            " says samples: " + std::to_string(m.info.samples) +
            (m.info.context_s > 0 ? " plus context_s " + std::to_string(m.info.context_s) + " s, " +
                                        std::to_string(m.info.input_samples()) + " columns"
                                  : "") +
            " (model.yaml does not match the model)");
  }
  CheckTensor(model, input, "input", kInputName, {-1, 6, m.info.input_samples()});
  if (signature.inputs.size() != 1) {
    throw InputError(model, 0, "",
                     "expected exactly one input ('imu'), the model has " +
                         std::to_string(signature.inputs.size()));
  }
  const int columns = 3 * m.info.modes;
  CheckTensor(model, signature.FindOutput(kDisplacementName), "output", kDisplacementName,
              {-1, columns});
  CheckTensor(model, signature.FindOutput(kLogSigmaName), "output", kLogSigmaName, {-1, columns});
  if (m.info.modes > 1) {
    CheckTensor(model, signature.FindOutput(kModeLogitName), "output", kModeLogitName,
                {-1, m.info.modes});
  }
  m.SetModes(m.info.modes);

  if (options.num_threads > 0) cv::setNumThreads(options.num_threads);
  try {
    m.net = cv::dnn::readNetFromONNX(model);
  } catch (const cv::Exception& e) {
    throw InputError(model, 0, "", std::string("OpenCV dnn cannot import the model: ") + e.what());
  }
  if (m.net.empty()) throw InputError(model, 0, "", "OpenCV dnn imported an empty network");
  m.net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  m.net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);

  // Dummy forward pass with a batch of two windows.
  const std::vector<float> zeros(static_cast<size_t>(2) * 6 * m.info.input_samples(), 0.0f);
  std::string problem;
  try {
    problem = m.Run(zeros.data(), 2);
  } catch (const cv::Exception& e) {
    problem = std::string("forward pass failed: ") + e.what();
  }
  if (!problem.empty()) throw InputError(model, 0, "", "dummy forward pass: " + problem);
}

DisplacementNetwork::~DisplacementNetwork() = default;
DisplacementNetwork::DisplacementNetwork(DisplacementNetwork&&) noexcept = default;
DisplacementNetwork& DisplacementNetwork::operator=(DisplacementNetwork&&) noexcept = default;

const DisplacementModelInfo& DisplacementNetwork::info() const { return impl_->info; }
double DisplacementNetwork::log_sigma_min() const { return impl_->log_sigma_min; }
double DisplacementNetwork::log_sigma_max() const { return impl_->log_sigma_max; }

ImuWindowOptions DisplacementNetwork::WindowOptions() const {
  ImuWindowOptions o;
  o.window_s = impl_->info.window_s;
  o.samples = impl_->info.samples;
  o.context_s = impl_->info.context_s;
  o.buffer_s = std::max(o.buffer_s, 2.0 * (o.window_s + o.context_s));
  return o;
}

bool DisplacementNetwork::Forward(const float* input, int batch, std::vector<float>* displacement,
                                  std::vector<float>* log_sigma, std::vector<float>* mode_logit) {
  CHECK_GT(batch, 0);
  Impl& m = *impl_;
  const std::string problem = m.Run(input, batch);
  CHECK(problem.empty()) << problem;  // shapes were validated at load
  const int columns = 3 * m.info.modes;
  const auto* d = m.outputs[0].ptr<float>();
  const auto* u = m.outputs[1].ptr<float>();
  displacement->assign(d, d + columns * batch);
  log_sigma->assign(u, u + columns * batch);
  auto finite = [](float v) { return std::isfinite(v); };
  bool ok = std::all_of(displacement->begin(), displacement->end(), finite) &&
            std::all_of(log_sigma->begin(), log_sigma->end(), finite);
  if (mode_logit != nullptr) {
    mode_logit->clear();
    if (m.info.modes > 1) {
      const auto* w = m.outputs[2].ptr<float>();
      mode_logit->assign(w, w + m.info.modes * batch);
      ok = ok && std::all_of(mode_logit->begin(), mode_logit->end(), finite);
    }
  }
  return ok;
}

bool DisplacementNetwork::Infer(const ImuWindow& window, DisplacementMeasurement* out,
                                std::string* why) {
  const int n = impl_->info.input_samples();
  if (window.samples != n || window.data.size() != static_cast<size_t>(6) * n) {
    if (why != nullptr) {
      *why = "window has " + std::to_string(window.samples) + " samples, the model expects " +
             std::to_string(n);
    }
    return false;
  }
  std::vector<float> d, u, logit;
  if (!Forward(window.data.data(), 1, &d, &u, &logit)) {
    if (why != nullptr) *why = "network output is not finite";
    return false;
  }
  out->t_start_ns = window.t_start_ns;
  out->t_end_ns = window.t_end_ns;
  out->yaw = window.yaw;
  const DisplacementModelInfo& info = impl_->info;
  // The mean-error and σ calibrations of model.yaml, then the clamp.
  auto displacement = [&](int column) {
    return static_cast<double>(d[column]) - info.displacement_offset_m[column % 3];
  };
  auto log_sigma = [&](int column) {
    return std::clamp<double>(u[column] + std::log(info.sigma_scale[column % 3]),
                              impl_->log_sigma_min, impl_->log_sigma_max);
  };
  out->mode = 0;
  out->modes.clear();
  if (info.modes == 1) {
    for (int k = 0; k < 3; ++k) {
      out->d[k] = displacement(k);
      out->raw_log_sigma[k] = u[k];
      out->log_sigma[k] = log_sigma(k);
    }
    return true;
  }
  // Mixture: every mode, with log softmax weights; the most probable one is the measurement.
  const float top = *std::max_element(logit.begin(), logit.end());
  double sum = 0.0;
  for (float l : logit) sum += std::exp(static_cast<double>(l - top));
  out->modes.resize(info.modes);
  for (int j = 0; j < info.modes; ++j) {
    DisplacementMode& mode = out->modes[j];
    mode.log_weight = static_cast<double>(logit[j] - top) - std::log(sum);
    for (int k = 0; k < 3; ++k) {
      mode.d[k] = displacement(3 * j + k);
      mode.raw_log_sigma[k] = u[3 * j + k];
      mode.log_sigma[k] = log_sigma(3 * j + k);
    }
  }
  const auto most_probable =
      std::max_element(out->modes.begin(), out->modes.end(),
                       [](const DisplacementMode& a, const DisplacementMode& b) {
                         return a.log_weight < b.log_weight;
                       });
  UseDisplacementMode(out, static_cast<int>(most_probable - out->modes.begin()));
  return true;
}

}  // namespace vikd
