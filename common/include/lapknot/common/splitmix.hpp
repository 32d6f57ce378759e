#pragma once
// splitmix64 (Steele, Lea & Flood 2014): a 64-bit state stepped by a constant and finalised by a
// mix; every seed, 0 included, gives a good stream. lapknot's seeded draws (varied hands, the
// virtual trainee) use it with their own mapping to [0, 1): the standard library's distributions
// differ between implementations, and a seed must name the same draw on every build.
#include <cstdint>

namespace lapknot {

class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1): the top 53 bits as a double's mantissa, exact on every build.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  bool chance(double probability) { return uniform() < probability; }

 private:
  std::uint64_t state_;
};

// A seed scrambled into a generator's starting state. Consecutive seeds used as states directly
// give correlated streams, so every stream starts from a hash of its seed.
inline std::uint64_t scrambled_seed(std::uint64_t seed) { return SplitMix64(seed).next(); }

}  // namespace lapknot
