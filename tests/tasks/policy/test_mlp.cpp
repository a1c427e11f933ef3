// The quantized policy network: kernels bit-exact on the whole network, int8 against float within
// the requirement (max 0.02 on the actions), input clipping and NaN handling.
#include <catch2/catch.hpp>

#include <limits>
#include <memory>
#include <vector>

#include "tasks/policy/mlp.hpp"
#include "tools/quantize/quantize.hpp"

using namespace aware;
using namespace aware::tasks::policy;
namespace q = aware::tools::quantize;

namespace {
std::unique_ptr<QuantPolicy> quantized(const FloatPolicy& fp, const std::vector<PolicyInput>& calib,
                                       q::QuantizeOptions opt = {}) {
  auto qp = std::make_unique<QuantPolicy>();
  std::string err;
  REQUIRE(q::quantize_policy(fp, calib, opt, qp.get(), nullptr, &err));
  return qp;
}
}  // namespace

TEST_CASE("scalar, AVX2 and AVX-VNNI inference give identical actions", "[policy]") {
  auto fp = std::make_unique<FloatPolicy>();
  q::random_policy(7, fp.get());
  const auto calib = q::synthetic_states(7, 50);
  const auto qp = quantized(*fp, calib, {.rounding = q::WeightRounding::kNearest});
  static Int8Policy scalar(Kernel::kScalar), other;
  int compared = 0;
  for (Kernel k : {Kernel::kAvx2, Kernel::kAvxVnni}) {
    if (!kernel_available(k)) continue;
    other.set_kernel(k);
    for (const auto& s : calib) {
      std::array<double, kActions> a{}, b{};
      scalar.infer(*qp, s, &a);
      other.infer(*qp, s, &b);
      REQUIRE(a == b);  // bit for bit
      ++compared;
    }
  }
  CHECK(compared > 0);
}

TEST_CASE("int8 actions stay within 0.02 of the float network on held-out states", "[policy]") {
  // Two random networks (one under sanitizers, where GPTQ's 3200 x 3200 Hessian is slow),
  // calibrated on one set of states and checked on another.
#ifdef AWARE_SANITIZE
  for (unsigned seed : {8u}) {
#else
  for (unsigned seed : {8u, 9u}) {
#endif
    auto fp = std::make_unique<FloatPolicy>();
    q::random_policy(seed, fp.get());
    const auto calib = q::synthetic_states(seed, 160), held_out = q::synthetic_states(seed + 100, 300);
    const auto qp = quantized(*fp, calib);
    const q::ErrorReport r = q::evaluate(*fp, *qp, held_out);
    INFO("seed " << seed << ": max " << r.max_abs_err << ", p99 " << r.p99_abs_err);
    CHECK(r.max_abs_err <= 0.02);
    CHECK(r.mean_abs_err < 0.005);
    // Round-to-nearest without corrections is measurably worse: the calibration steps matter.
    const auto rtn = quantized(*fp, calib, {.rounding = q::WeightRounding::kNearest, .bias_correction = false});
    CHECK(q::evaluate(*fp, *rtn, held_out).mean_abs_err > r.mean_abs_err);
  }
}

TEST_CASE("out-of-range and NaN inputs are clipped and counted", "[policy][fault]") {
  auto fp = std::make_unique<FloatPolicy>();
  q::random_policy(9, fp.get());
  auto calib = q::synthetic_states(9, 20);
  const auto qp = quantized(*fp, calib, {.rounding = q::WeightRounding::kNearest});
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
