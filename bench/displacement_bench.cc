// Learned displacement inference: one 1 s window through the shipped ONNX model (OpenCV dnn,
// one thread), the per-node cost that FG-IKD adds before its factor.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "vikd/learning/displacement_network.h"

namespace vikd {
namespace {

void BM_DisplacementForward(benchmark::State& state) {
  DisplacementNetworkOptions o;
  o.model_path = std::string(VIKD_SOURCE_DIR) + "/data/models/displacement.onnx";
  o.num_threads = 1;
  DisplacementNetwork network(o);
  const int batch = static_cast<int>(state.range(0));
  std::mt19937 rng(7);
  std::normal_distribution<float> n(0.0f, 1.0f);
  std::vector<float> input(static_cast<size_t>(batch) * 6 * 400);
  for (float& x : input) x = n(rng);
  for (int k = 0; k < batch; ++k) {
    for (int s = 0; s < 400; ++s) input[(k * 6 + 5) * 400 + s] += 9.81f;  // az ≈ +g
  }
  std::vector<float> d, u;
  for (auto _ : state) {
    if (!network.Forward(input.data(), batch, &d, &u)) state.SkipWithError("forward failed");
    benchmark::DoNotOptimize(d.data());
  }
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_DisplacementForward)->Arg(1)->Arg(8)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vikd
