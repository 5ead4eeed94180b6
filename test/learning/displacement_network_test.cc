#include "vikd/learning/displacement_network.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>

#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/learning/onnx_signature.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;

std::string Fixture(const std::string& name) {
  return testing::SourcePath("test/learning/fixtures/" + name);
}

std::vector<float> ReadFloats(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  in.seekg(0, std::ios::end);
  const auto bytes = static_cast<size_t>(in.tellg());
  in.seekg(0);
  std::vector<float> v(bytes / sizeof(float));
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(bytes));
  return v;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

DisplacementNetworkOptions Options(const std::string& model, const std::string& config = "") {
  DisplacementNetworkOptions o;
  o.model_path = model;
  o.config_path = config;
  return o;
}

// Expects construction to throw InputError whose message contains every `needles` entry.
void ExpectLoadError(const DisplacementNetworkOptions& o, const std::vector<std::string>& needles) {
  try {
    DisplacementNetwork net(o);
    ADD_FAILURE() << "expected InputError for " << o.model_path;
  } catch (const InputError& e) {
    const std::string what = e.what();
    for (const auto& n : needles) {
      EXPECT_NE(what.find(n), std::string::npos) << "'" << n << "' not in: " << what;
    }
  }
}

// Compares the network on a [batch, 6, samples + context] input with reference outputs.
// A mixture model's mode logits are compared too when `l_ref` is given.
void ExpectMatchesReference(DisplacementNetwork* net, const std::vector<float>& input,
                            const std::vector<float>& d_ref, const std::vector<float>& u_ref,
                            double tolerance, const std::vector<float>& l_ref = {}) {
  const int batch = static_cast<int>(d_ref.size() / (3 * net->info().modes));
  ASSERT_EQ(input.size(), static_cast<size_t>(batch) * 6 * net->info().input_samples());
  std::vector<float> d, u, l;
  ASSERT_TRUE(net->Forward(input.data(), batch, &d, &u, &l));
  ASSERT_EQ(d.size(), d_ref.size());
  ASSERT_EQ(u.size(), u_ref.size());
  ASSERT_EQ(l.size(), l_ref.size());
  double max_diff = 0.0;
  for (size_t i = 0; i < d.size(); ++i) {
    EXPECT_NEAR(d[i], d_ref[i], tolerance) << "displacement " << i;
    EXPECT_NEAR(u[i], u_ref[i], tolerance) << "log_sigma " << i;
    max_diff = std::max<double>({max_diff, std::abs(d[i] - d_ref[i]), std::abs(u[i] - u_ref[i])});
  }
  for (size_t i = 0; i < l.size(); ++i) {
    EXPECT_NEAR(l[i], l_ref[i], tolerance) << "mode_logit " << i;
    max_diff = std::max<double>(max_diff, std::abs(l[i] - l_ref[i]));
  }
  std::printf("max |OpenCV - PyTorch| over %d windows: %.3g\n", batch, max_diff);
}

TEST(OnnxSignature, ReadsDeclaredShapes) {
  const OnnxSignature s = ReadOnnxSignature(Fixture("tiny.onnx"));
  ASSERT_EQ(s.inputs.size(), 1u);  // initializers are not inputs
  EXPECT_EQ(s.inputs[0].name, "imu");
  EXPECT_EQ(s.inputs[0].elem_type, 1);
  EXPECT_EQ(ShapeToString(s.inputs[0].shape), "[?,6,400]");
  ASSERT_NE(s.FindOutput("displacement"), nullptr);
  EXPECT_EQ(ShapeToString(s.FindOutput("displacement")->shape), "[?,3]");
  EXPECT_EQ(ShapeToString(s.FindOutput("log_sigma")->shape), "[?,3]");
  EXPECT_EQ(ShapeToString(ReadOnnxSignature(Fixture("wrong_input.onnx")).inputs[0].shape),
            "[?,6,200]");
}

TEST(OnnxSignature, RejectsMissingAndMalformedFiles) {
  EXPECT_THROW(ReadOnnxSignature(Fixture("absent.onnx")), InputError);
  const std::string dir = testing::TempDir("onnx_signature");
  WriteText(dir + "/garbage.onnx", "this is not a protobuf \xff\xff\xff\xff\xff\xff\xff");
  EXPECT_THROW(ReadOnnxSignature(dir + "/garbage.onnx"), InputError);
  // Truncated real model.
  const std::string bytes = ReadText(Fixture("tiny.onnx"));
  WriteText(dir + "/truncated.onnx", bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(ReadOnnxSignature(dir + "/truncated.onnx"), InputError);
  fs::remove_all(dir);
}

// The C++ (OpenCV dnn) outputs equal PyTorch's on fixed inputs (apps/train/make_fixture.py).
TEST(DisplacementNetwork, MatchesPyTorchOnFixture) {
  DisplacementNetwork net(Options(Fixture("tiny.onnx")));
  EXPECT_EQ(net.info().samples, 400);
  EXPECT_EQ(net.info().width, 4);
  EXPECT_GT(net.info().parameters, 0);
  EXPECT_EQ(net.info().config_path, Fixture("tiny.yaml"));
  EXPECT_DOUBLE_EQ(net.log_sigma_min(), -6.0);
  EXPECT_DOUBLE_EQ(net.log_sigma_max(), 1.0);
  const auto input = ReadFloats(Fixture("inputs.bin"));
  const auto d_ref = ReadFloats(Fixture("expected_displacement.bin"));
  const auto u_ref = ReadFloats(Fixture("expected_log_sigma.bin"));
  ASSERT_EQ(d_ref.size(), 9u);
  ExpectMatchesReference(&net, input, d_ref, u_ref, 1e-4);

  // One window at a time through Infer (batch 1) gives the same numbers, û clamped.
  for (int b = 0; b < 3; ++b) {
    ImuWindow w;
    w.samples = 400;
    w.t_start_ns = 1000 * b;
    w.t_end_ns = w.t_start_ns + 1'000'000'000;
    w.yaw = 0.3;
    w.data.assign(input.begin() + b * 2400, input.begin() + (b + 1) * 2400);
    DisplacementMeasurement m;
    std::string why;
    ASSERT_TRUE(net.Infer(w, &m, &why)) << why;
    EXPECT_EQ(m.t_end_ns, w.t_end_ns);
    EXPECT_DOUBLE_EQ(m.yaw, 0.3);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(m.d[k], d_ref[3 * b + k], 1e-4);
      EXPECT_NEAR(m.raw_log_sigma[k], u_ref[3 * b + k], 1e-4);
      EXPECT_DOUBLE_EQ(m.log_sigma[k], std::clamp(m.raw_log_sigma[k], -6.0, 1.0));
      EXPECT_NEAR(m.Covariance()(k, k), std::exp(2.0 * m.log_sigma[k]), 1e-12);
    }
  }
}

// A two-mode mixture (model.yaml `modes: 2`): OpenCV reproduces PyTorch on all three outputs,
// Infer keeps every mode with its log softmax weight and reports the most probable one.
TEST(DisplacementNetwork, MixtureModelMatchesPyTorchAndKeepsEveryMode) {
  DisplacementNetwork net(Options(Fixture("tiny_modes.onnx")));
  EXPECT_EQ(net.info().modes, 2);
  const auto input = ReadFloats(Fixture("inputs.bin"));
  const auto d_ref = ReadFloats(Fixture("expected_modes_displacement.bin"));
  const auto u_ref = ReadFloats(Fixture("expected_modes_log_sigma.bin"));
  const auto l_ref = ReadFloats(Fixture("expected_mode_logit.bin"));
  ASSERT_EQ(d_ref.size(), 18u);
  ASSERT_EQ(l_ref.size(), 6u);
  std::vector<float> d, u, logit;
  ASSERT_TRUE(net.Forward(input.data(), 3, &d, &u, &logit));
  ASSERT_EQ(d.size(), 18u);
  ASSERT_EQ(u.size(), 18u);
  ASSERT_EQ(logit.size(), 6u);
  for (size_t i = 0; i < d.size(); ++i) {
    EXPECT_NEAR(d[i], d_ref[i], 1e-4) << i;
    EXPECT_NEAR(u[i], u_ref[i], 1e-4) << i;
  }
  for (size_t i = 0; i < logit.size(); ++i) EXPECT_NEAR(logit[i], l_ref[i], 1e-4) << i;

  for (int b = 0; b < 3; ++b) {
    ImuWindow w;
    w.samples = 400;
    w.data.assign(input.begin() + b * 2400, input.begin() + (b + 1) * 2400);
    DisplacementMeasurement m;
    ASSERT_TRUE(net.Infer(w, &m));
    ASSERT_EQ(m.modes.size(), 2u);
    const double l0 = l_ref[2 * b], l1 = l_ref[2 * b + 1];
    const double log_norm = std::log(std::exp(l0) + std::exp(l1));
    EXPECT_NEAR(m.modes[0].log_weight, l0 - log_norm, 1e-4);
    EXPECT_NEAR(m.modes[1].log_weight, l1 - log_norm, 1e-4);
    EXPECT_EQ(m.mode, l1 > l0 ? 1 : 0);
    for (int j = 0; j < 2; ++j) {
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(m.modes[j].d[k], d_ref[6 * b + 3 * j + k], 1e-4);
        EXPECT_NEAR(m.modes[j].raw_log_sigma[k], u_ref[6 * b + 3 * j + k], 1e-4);
        EXPECT_DOUBLE_EQ(m.modes[j].log_sigma[k],
                         std::clamp(m.modes[j].raw_log_sigma[k], -6.0, 1.0));
      }
    }
    EXPECT_EQ(m.d, m.modes[m.mode].d);
    EXPECT_EQ(m.log_sigma, m.modes[m.mode].log_sigma);
  }
}

// A one-mode model's yaml with `modes: 2` does not match its outputs: a load error naming the
// file, not a crash at the first window.
TEST(DisplacementNetwork, ModesThatDisagreeWithTheOutputsAreALoadError) {
  const std::string dir = testing::TempDir("modes_mismatch");
  fs::copy_file(Fixture("tiny.onnx"), dir + "/tiny.onnx");
  WriteText(dir + "/tiny.yaml", ReadText(Fixture("tiny.yaml")) + "modes: 2\n");
  ExpectLoadError(Options(dir + "/tiny.onnx"), {"tiny.onnx", "'displacement'", "[?,6]"});
  WriteText(dir + "/tiny.yaml", ReadText(Fixture("tiny.yaml")) + "modes: 0\n");
  ExpectLoadError(Options(dir + "/tiny.onnx"), {"tiny.yaml", "modes"});
}

TEST(DisplacementNetwork, ClampsLogSigmaToTheOptionRange) {
  auto o = Options(Fixture("tiny.onnx"));
  o.use_model_clamp = false;
  o.log_sigma_min = -0.01;
  o.log_sigma_max = 0.01;
  DisplacementNetwork net(o);
  const auto input = ReadFloats(Fixture("inputs.bin"));
  ImuWindow w;
  w.samples = 400;
  w.data.assign(input.begin(), input.begin() + 2400);
  DisplacementMeasurement m;
  ASSERT_TRUE(net.Infer(w, &m));
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(m.log_sigma[k], -0.01);
    EXPECT_LE(m.log_sigma[k], 0.01);
  }
  // A window of the wrong length is refused.
  w.samples = 200;
  w.data.resize(1200);
  std::string why;
  EXPECT_FALSE(net.Infer(w, &m, &why));
  EXPECT_NE(why.find("200"), std::string::npos);
}

// The tiny fixture's first window through the tiny model, once with `extra` appended to its
// model.yaml and once as shipped: fills `calibrated` and `plain`, returns the calibrated info.
DisplacementModelInfo InferWithExtraYaml(const std::string& name, const std::string& extra,
                                         DisplacementMeasurement* calibrated,
                                         DisplacementMeasurement* plain) {
  const std::string dir = testing::TempDir(name);
  fs::copy_file(Fixture("tiny.onnx"), dir + "/tiny.onnx");
  WriteText(dir + "/tiny.yaml", ReadText(Fixture("tiny.yaml")) + "\n" + extra);
  DisplacementNetwork a(Options(dir + "/tiny.onnx"));
  DisplacementNetwork b(Options(Fixture("tiny.onnx")));
  const auto input = ReadFloats(Fixture("inputs.bin"));
  ImuWindow w;
  w.samples = 400;
  w.data.assign(input.begin(), input.begin() + 2400);
  EXPECT_TRUE(a.Infer(w, calibrated));
  EXPECT_TRUE(b.Infer(w, plain));
  EXPECT_EQ(b.info().sigma_scale, Eigen::Vector3d::Ones());
  EXPECT_EQ(b.info().displacement_offset_m, Eigen::Vector3d::Zero());
  fs::remove_all(dir);
  return a.info();
}

// sigma_scale (post-training calibration) multiplies σ before the clamp: û' = û + log s.
TEST(DisplacementNetwork, SigmaScaleCalibratesTheOutput) {
  DisplacementMeasurement a, b;
  const DisplacementModelInfo info = InferWithExtraYaml(
      "sigma_scale", "sigma_scale: [2.0, 0.5, 1.0]\nerror_correlation_s: [4.0, 3.0, 0.5]\n", &a,
      &b);
  const Eigen::Vector3d s(2.0, 0.5, 1.0);
  EXPECT_EQ(info.sigma_scale, s);
  EXPECT_EQ(info.error_correlation_s, Eigen::Vector3d(4.0, 3.0, 0.5));
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(a.d[k], b.d[k]);
    EXPECT_EQ(a.raw_log_sigma[k], b.raw_log_sigma[k]);
    EXPECT_NEAR(a.log_sigma[k], std::clamp(b.raw_log_sigma[k] + std::log(s[k]), -6.0, 1.0), 1e-12);
  }
}

// displacement_offset_m (post-training mean-error calibration) is subtracted from d̂; σ stays.
TEST(DisplacementNetwork, DisplacementOffsetCorrectsTheMean) {
  DisplacementMeasurement a, b;
  const DisplacementModelInfo info = InferWithExtraYaml(
      "displacement_offset", "displacement_offset_m: [0.02, -0.01, 0.0015]\n", &a, &b);
  const Eigen::Vector3d offset(0.02, -0.01, 0.0015);
  EXPECT_EQ(info.displacement_offset_m, offset);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(a.d[k], b.d[k] - offset[k], 1e-12);
    EXPECT_EQ(a.log_sigma[k], b.log_sigma[k]);
  }
}

TEST(DisplacementNetwork, WindowOptionsFollowTheModel) {
  DisplacementNetwork net(Options(Fixture("tiny.onnx")));
  const ImuWindowOptions w = net.WindowOptions();
  EXPECT_EQ(w.samples, 400);
  EXPECT_DOUBLE_EQ(w.window_s, 1.0);
  EXPECT_TRUE(w.IsValid(nullptr));
}

TEST(DisplacementNetwork, RejectsBadOptions) {
  DisplacementNetworkOptions o;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THROW(DisplacementNetwork{o}, InputError);
  o = Options(Fixture("tiny.onnx"));
  o.use_model_clamp = false;
  o.log_sigma_min = 2.0;
  o.log_sigma_max = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
}

TEST(DisplacementNetwork, MissingModelFile) {
  ExpectLoadError(Options(Fixture("does_not_exist.onnx")), {"does_not_exist.onnx", "not found"});
}

TEST(DisplacementNetwork, MissingModelYaml) {
  const std::string dir = testing::TempDir("missing_yaml");
  fs::copy_file(Fixture("tiny.onnx"), dir + "/net.onnx");
  ExpectLoadError(Options(dir + "/net.onnx"), {"model.yaml", "not found"});
  // model.yaml beside it is found when there is no <stem>.yaml.
  fs::copy_file(Fixture("tiny.yaml"), dir + "/model.yaml");
  DisplacementNetwork net(Options(dir + "/net.onnx"));
  EXPECT_EQ(net.info().config_path, dir + "/model.yaml");
  fs::remove_all(dir);
}

TEST(DisplacementNetwork, WrongInputShape) {
  ExpectLoadError(Options(Fixture("wrong_input.onnx")),
                  {"wrong_input.onnx", "200", "samples: 400"});
}

TEST(DisplacementNetwork, WrongOutputShape) {
  ExpectLoadError(Options(Fixture("wrong_output.onnx")),
                  {"wrong_output.onnx", "displacement", "[?,2]", "[?,3]"});
}

TEST(DisplacementNetwork, WrongInputName) {
  ExpectLoadError(Options(Fixture("wrong_name.onnx")), {"wrong_name.onnx", "'imu'"});
}

TEST(DisplacementNetwork, NotAnOnnxFile) {
  const std::string dir = testing::TempDir("not_onnx");
  WriteText(dir + "/bad.onnx", "\x08\x07\x3a\xff\xff\xff\xff\x0f");
  fs::copy_file(Fixture("tiny.yaml"), dir + "/bad.yaml");
  ExpectLoadError(Options(dir + "/bad.onnx"), {"bad.onnx", "not a valid ONNX model"});
  fs::remove_all(dir);
}

// model.yaml that does not match the model, or is malformed: each names the file and field.
TEST(DisplacementNetwork, ModelYamlMismatch) {
  const std::string dir = testing::TempDir("yaml_mismatch");
  const std::string good = ReadText(Fixture("tiny.yaml"));
  struct Case {
    std::string from, to;
    std::vector<std::string> needles;
  };
  const std::vector<Case> cases = {
      {"samples: 400", "samples: 200", {"samples"}},
      {"rate_hz: 400.0\nsamples: 400", "rate_hz: 200.0\nsamples: 200", {"200", "400"}},
      {"channels: [wx, wy, wz, ax, ay, az]", "channels: [ax, ay, az, wx, wy, wz]", {"channels"}},
      {"frame: heading", "frame: world", {"frame"}},
      {"log_sigma_clamp: [-6.0, 1.0]", "log_sigma_clamp: [1.0, -6.0]", {"log_sigma_clamp"}},
      {"log_sigma_clamp: [-6.0, 1.0]", "", {"log_sigma_clamp", "missing"}},
      {"format: vikd-displacement-model", "format: something-else", {"format"}},
      {"window_s: 1.0", "window_s: [1, 2]", {"window_s"}},
      {"samples: 400", "samples: [400", {"bad.yaml"}},  // not valid YAML
      {"samples: 400", "samples: 400\nsigma_scale: [1.0, 0.0, 2.0]", {"sigma_scale"}},
      {"samples: 400", "samples: 400\nsigma_scale: [1.0, 2.0]", {"sigma_scale"}},
      {"samples: 400",
       "samples: 400\ndisplacement_offset_m: [0.0, 0.0]",
       {"displacement_offset_m"}},
      {"samples: 400",
       "samples: 400\ndisplacement_offset_m: [0.0, .nan, 0.0]",
       {"displacement_offset_m"}},
      {"samples: 400",
       "samples: 400\nerror_correlation_s: [1.0, -1.0, 2.0]",
       {"error_correlation_s"}},
      {"samples: 400", "samples: 400\ncontext_s: -1.0", {"context_s"}},
      {"samples: 400", "samples: 400\ncontext_s: 0.001", {"context_s"}},
      // A context the ONNX input does not have: 400 columns against 400 + 400.
      {"samples: 400", "samples: 400\ncontext_s: 1.0", {"context_s", "800 columns"}},
  };
  for (const Case& c : cases) {
    const size_t at = good.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    std::string text = good;
    text.replace(at, c.from.size(), c.to);
    WriteText(dir + "/bad.yaml", text);
    std::vector<std::string> needles = c.needles;
    needles.push_back("bad.yaml");
    ExpectLoadError(Options(Fixture("tiny.onnx"), dir + "/bad.yaml"), needles);
  }
  fs::remove_all(dir);
}

// Runs a model exported by the Python tests (test/python): VIKD_TEST_MODEL_DIR holds
// displacement.onnx + model.yaml, inputs.bin and expected_{displacement,log_sigma}.bin.
TEST(DisplacementNetwork, ExternalModelMatchesPyTorch) {
  const char* dir = std::getenv("VIKD_TEST_MODEL_DIR");
  if (dir == nullptr || *dir == '\0') {
    GTEST_SKIP() << "VIKD_TEST_MODEL_DIR not set (set by test/python/run_python_tests.sh)";
  }
  const std::string d(dir);
  DisplacementNetwork net(Options(d + "/displacement.onnx"));
  ExpectMatchesReference(
      &net, ReadFloats(d + "/inputs.bin"), ReadFloats(d + "/expected_displacement.bin"),
      ReadFloats(d + "/expected_log_sigma.bin"), 1e-4,
      net.info().modes > 1 ? ReadFloats(d + "/expected_mode_logit.bin") : std::vector<float>{});
}

// The shipped model, when present, loads and is consistent with its model.yaml.
TEST(DisplacementNetwork, ShippedModelLoads) {
  const std::string path = testing::SourcePath("data/models/displacement.onnx");
  if (!fs::exists(path)) GTEST_SKIP() << path << " not shipped yet";
  DisplacementNetwork net(Options(path));
  EXPECT_EQ(net.info().samples, 400);
  std::vector<float> zeros(2400, 0.0f), d, u;
  for (int k = 0; k < 400; ++k) zeros[5 * 400 + k] = 9.81f;  // standing still
  ASSERT_TRUE(net.Forward(zeros.data(), 1, &d, &u));
  // Standing still: no displacement, and a small σ (the values on real windows are checked
  // against the recorded test error by ShippedModel.* in the system tests).
  std::printf("[ model ] standing still: d = (%.4f, %.4f, %.4f) m, sigma = (%.4f, %.4f, %.4f) m\n",
              d[0], d[1], d[2], std::exp(u[0]), std::exp(u[1]), std::exp(u[2]));
  for (int a = 0; a < 3; ++a) {
    EXPECT_LT(std::abs(d[a]), 0.02) << a;
    EXPECT_LT(std::exp(u[a]), 0.02) << a;
  }
}

}  // namespace
}  // namespace vikd
