// Portable seeded random numbers for the simulator.
//
// std::mt19937's output sequence is specified by the standard, but std::*_distribution are not
// (libstdc++ and libc++ give different numbers). The simulator promises byte-identical output
// for a seed, so it draws only through this class, which maps raw 32-bit words to numbers with
// fixed formulas. Each subsystem gets its own stream (seed, stream id) so adding draws in one
// model does not change the others.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <random>

namespace vikd {
namespace sim {

class Random {
 public:
  /// Stream `stream` of seed `seed`: independent, reproducible sequences.
  explicit Random(uint32_t seed, uint32_t stream = 0) {
    std::seed_seq seq{seed, stream, 0x5eed5eedu};
    engine_.seed(seq);
  }

  /// Uniform in [0, 1) with 53 random bits.
  double Uniform() {
    const uint64_t hi = engine_() >> 5;  // 27 bits
    const uint64_t lo = engine_() >> 6;  // 26 bits
    return static_cast<double>((hi << 26) | lo) * (1.0 / 9007199254740992.0);
  }
  double Uniform(double a, double b) { return a + (b - a) * Uniform(); }
  /// Standard normal (Box-Muller; the second value of each pair is kept for the next call).
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * M_PI * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * M_PI * u2);
  }
  double Normal(double sigma) { return sigma * Normal(); }
  Eigen::Vector3d Normal3(double sigma) {
    const double x = Normal(sigma), y = Normal(sigma), z = Normal(sigma);
    return Eigen::Vector3d(x, y, z);
  }
  bool Bernoulli(double p) { return Uniform() < p; }
  /// Uniform integer in [0, n), n > 0.
  int UniformInt(int n) { return static_cast<int>(Uniform() * n); }
  /// +1 or −1 with equal probability.
  double Sign() { return Bernoulli(0.5) ? 1.0 : -1.0; }
  /// Unit vector with uniformly distributed direction.
  Eigen::Vector3d UnitVector() {
    const double z = Uniform(-1.0, 1.0), a = Uniform(0.0, 2.0 * M_PI);
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    return Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z);
  }

 private:
  std::mt19937 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace sim
}  // namespace vikd
