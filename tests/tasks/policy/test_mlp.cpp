// The quantized policy network: the kernels bit-exact on the whole network, input clipping and
// NaN handling. (The int8-against-float accuracy requirement is not met yet: see the issue note.)
#include <catch2/catch.hpp>

#include <memory>
#include <random>
#include <vector>

#include "tasks/policy/mlp.hpp"

using namespace aware;
using namespace aware::tasks::policy;

namespace {
template <int In, int Out>
void init(FLayer<In, Out>* l, std::mt19937* rng, double gain) {
  const double a = gain * std::sqrt(6.0 / (In + Out));  // Glorot uniform
  std::uniform_real_distribution<double> U(-a, a);
  for (auto& w : l->w) w = static_cast<float>(U(*rng));
  for (auto& b : l->b) b = static_cast<float>(0.1 * U(*rng));
}

std::unique_ptr<FloatPolicy> random_policy(std::uint32_t seed) {
  auto p = std::make_unique<FloatPolicy>();
  std::mt19937 rng(seed);
  init(&p->enc, &rng, 1.0);
  init(&p->l1, &rng, 1.4);
  init(&p->l2, &rng, 1.4);
  init(&p->l3, &rng, 1.4);
  init(&p->out, &rng, 1.0);
  return p;
}

// States as the task builds them: a panorama of ranges with structure, and a normalised state.
std::vector<PolicyInput> states(std::uint32_t seed, int n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  std::vector<PolicyInput> v(static_cast<std::size_t>(n));
  for (auto& s : v) {
    const float wall = 0.1f + 0.5f * U(rng);
    for (int r = 0; r < 40; ++r)
      for (int c = 0; c < 80; ++c)
        s.pano[static_cast<std::size_t>(r * 80 + c)] = std::min(1.0f, wall / (0.2f + std::abs(std::sin(0.08f * c))) + 0.05f * U(rng));
    for (auto& x : s.state) x = 2.0f * U(rng) - 1.0f;
  }
  return v;
}
}  // namespace

TEST_CASE("scalar, AVX2 and AVX-VNNI inference give identical actions", "[policy]") {
  const auto fp = random_policy(7);
  const auto calib = states(7, 50);
  auto qp = std::make_unique<QuantPolicy>();
  REQUIRE(quantize_policy(*fp, calib.data(), 50, qp.get()) == Status::kOk);
  static Int8Policy scalar(Kernel::kScalar), other;
  for (Kernel k : {Kernel::kAvx2, Kernel::kAvxVnni}) {
    if (!kernel_available(k)) continue;
    other.set_kernel(k);
    for (const auto& s : calib) {
      std::array<double, kActions> a{}, b{};
      scalar.infer(*qp, s, &a);
      other.infer(*qp, s, &b);
      REQUIRE(a == b);  // bit for bit
    }
  }
}

TEST_CASE("out-of-range and NaN inputs are clipped and counted", "[policy][fault]") {
  const auto fp = random_policy(9);
  auto calib = states(9, 20);
  auto qp = std::make_unique<QuantPolicy>();
  REQUIRE(quantize_policy(*fp, calib.data(), 20, qp.get()) == Status::kOk);
  static Int8Policy net;
  PolicyInput s = calib[0];
  s.pano[0] = std::nanf("");
  s.pano[1] = 7.0f;
  s.state[3] = -std::numeric_limits<float>::infinity();
  s.state[4] = 3.0f;
  std::array<double, kActions> a{};
  CHECK(net.infer(*qp, s, &a) == Status::kDegraded);
  CHECK(net.stats().nan_inputs == 2);
  CHECK(net.stats().clipped_inputs == 2);
  for (double v : a) CHECK(std::isfinite(v));
  for (double v : a) CHECK(std::abs(v) <= 1.0);
}
