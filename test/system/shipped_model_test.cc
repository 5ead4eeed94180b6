// The shipped displacement model against the test-split numbers its model.yaml records (and
// docs/RESULTS.md "Network test error" quotes): the test sequences are simulated again with the
// commands of apps/train/make_training_data.sh, exported with the C++ window builder
// (vikd_export_windows --write_windows, the inputs the Python dataset builds), run through the
// C++ inference, and the per-axis RMSE, the calibrated within-1σ fractions and the window
// count must reproduce the record. A simulator or exporter change that moves the data away from
// what the model was trained and tested on, or an inference change, fails here.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include "test_paths.h"
#include "vikd/learning/displacement_network.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;

// A C-order .npy array (version 1 or 2) of `descr` ('<f4', '<f8'): its shape and raw bytes.
struct Npy {
  std::vector<int64_t> shape;
  std::string bytes;
};

Npy ReadNpy(const std::string& path, const std::string& descr) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << path;
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Npy out;
  if (data.size() < 12 || data.compare(0, 6, "\x93NUMPY") != 0) {
    ADD_FAILURE() << path << ": not a .npy file";
    return out;
  }
  const bool v1 = data[6] == 1;
  const auto b = [&](size_t i) { return static_cast<size_t>(static_cast<unsigned char>(data[i])); };
  const size_t len = v1 ? b(8) | b(9) << 8 : b(8) | b(9) << 8 | b(10) << 16 | b(11) << 24;
  const size_t start = (v1 ? 10 : 12) + len;
  const std::string header = data.substr(v1 ? 10 : 12, len);
  EXPECT_NE(header.find("'descr': '" + descr + "'"), std::string::npos) << path << header;
  EXPECT_NE(header.find("'fortran_order': False"), std::string::npos) << path << header;
  const std::string dims = header.substr(header.find("'shape': ("));
  std::regex number("[0-9]+");
  const size_t close = dims.find(')');
  const std::string inside = dims.substr(10, close - 10);
  for (auto it = std::sregex_iterator(inside.begin(), inside.end(), number);
       it != std::sregex_iterator(); ++it) {
    out.shape.push_back(std::stoll(it->str()));
  }
  out.bytes = data.substr(start);
  return out;
}

bool RunQuietly(const std::string& command) {
  return std::system((command + " > /dev/null").c_str()) == 0;
}

TEST(ShippedModel, ReproducesTheTestErrorItsModelYamlRecords) {
  const std::string apps = std::string(VIKD_BINARY_DIR) + "/apps/";
  for (const char* tool : {"vikd_simulate", "vikd_export_windows"}) {
    if (!fs::exists(apps + tool)) GTEST_SKIP() << apps + tool << " not built";
  }
  const std::string model_dir = testing::SourcePath("data/models");
  const YAML::Node yaml = YAML::LoadFile(model_dir + "/model.yaml");
  const YAML::Node test = yaml["metrics"]["test"];
  ASSERT_TRUE(test) << "model.yaml has no metrics.test";
  const std::string dir = testing::TempDir("shipped_model");

  // 1. The test sequences, as make_training_data.sh simulates them (names like
  //    "slippery_120s_seed9201": scenario, duration, seed).
  const std::regex name_re("([a-z]+)_([0-9]+)s_seed([0-9]+)");
  std::vector<std::string> names;
  for (const YAML::Node& n : yaml["training"]["sequences"]["test"]) {
    const std::string name = n.as<std::string>();
    std::smatch m;
    ASSERT_TRUE(std::regex_match(name, m, name_re)) << name;
    ASSERT_TRUE(RunQuietly(apps + "vikd_simulate --scenario=" + m[1].str() +
                           " --duration_s=" + m[2].str() + " --seed=" + m[3].str() +
                           " --camera=false --out=" + dir + "/raw/" + name + " --progress=off"))
        << name;
    names.push_back(name);
  }
  ASSERT_EQ(names.size(), 8u);
  ASSERT_TRUE(RunQuietly(apps + "vikd_export_windows --sequence=" + dir + "/raw --out=" + dir +
                         "/export --write_windows --stride_hz=" +
                         std::to_string(yaml["training"]["stride_hz"].as<double>())));

  // 2. Inference over every window; errors as train.py's metrics() computes them.
  DisplacementNetworkOptions o;
  o.model_path = model_dir + "/displacement.onnx";
  DisplacementNetwork net(o);
  const DisplacementModelInfo& info = net.info();
  std::array<double, 3> sq{}, within{};
  int64_t windows = 0;
  for (const std::string& name : names) {
    const Npy x = ReadNpy(dir + "/export/" + name + "/windows.npy", "<f4");
    const Npy y = ReadNpy(dir + "/export/" + name + "/window_targets.npy", "<f8");
    ASSERT_EQ(x.shape.size(), 3u);
    ASSERT_EQ(x.shape[1] * x.shape[2], 6 * info.samples);
    ASSERT_EQ(y.shape.at(0), x.shape[0]);
    const auto* in = reinterpret_cast<const float*>(x.bytes.data());
    const auto* truth = reinterpret_cast<const double*>(y.bytes.data());
    const int64_t n = x.shape[0], per = 6 * info.samples;
    for (int64_t k0 = 0; k0 < n; k0 += 256) {
      const int batch = static_cast<int>(std::min<int64_t>(256, n - k0));
      std::vector<float> d, u;
      ASSERT_TRUE(net.Forward(in + k0 * per, batch, &d, &u));
      for (int b = 0; b < batch; ++b) {
        for (int a = 0; a < 3; ++a) {
          const double e = truth[(k0 + b) * 3 + a] - d[b * 3 + a];
          const double log_sigma = std::clamp(u[b * 3 + a] + std::log(info.sigma_scale[a]),
                                              info.log_sigma_min, info.log_sigma_max);
          sq[a] += e * e;
          within[a] += std::abs(e) < std::exp(log_sigma) ? 1.0 : 0.0;
        }
      }
    }
    windows += n;
  }

  // 3. Against the record.
  EXPECT_EQ(windows, test["windows"].as<int64_t>());
  const char* axes[] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const double rmse = std::sqrt(sq[a] / static_cast<double>(windows));
    const double frac = within[a] / static_cast<double>(windows);
    const double rmse_rec = test["rmse_m"][axes[a]].as<double>();
    const double frac_rec = test["within_1sigma"][axes[a]].as<double>();
    std::printf("[ model ] %s: RMSE %.4f m (model.yaml %.4f), within 1 sigma %.3f (%.3f)\n",
                axes[a], rmse, rmse_rec, frac, frac_rec);
    // float32 inference in OpenCV against PyTorch's: the same windows, so the same numbers
    // to well under a percent.
    EXPECT_NEAR(rmse, rmse_rec, 0.01 * rmse_rec) << axes[a];
    EXPECT_NEAR(frac, frac_rec, 0.005) << axes[a];
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace vikd
