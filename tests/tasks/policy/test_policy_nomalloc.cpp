// Zero heap allocations per policy step (state encoding, inference on every kernel, weight map).
#include <catch2/catch.hpp>

#include <memory>
#include <vector>

#include "core/cycle_guard.hpp"
#include "tasks/policy/policy.hpp"
#include "tools/alloc/alloc_counter.hpp"
#include "tools/quantize/quantize.hpp"

using namespace aware;
using namespace aware::tasks;
namespace q = aware::tools::quantize;

TEST_CASE("zero heap allocations per policy step on every kernel", "[policy][nomalloc]") {
  auto fp = std::make_unique<policy::FloatPolicy>();
  q::random_policy(5, fp.get());
  auto qp = std::make_unique<policy::QuantPolicy>();
  std::string err;
  REQUIRE(q::quantize_policy(*fp, q::synthetic_states(5, 20), {.rounding = q::WeightRounding::kNearest}, qp.get(),
                             nullptr, &err));
  std::vector<std::uint8_t> file(policy::kQuantFileBytes);
  std::size_t n = 0;
  policy::StateEncoding enc{};
  enc.action.hold_frames = 1;  // infer every step
  REQUIRE(policy::encode_policy(*qp, enc, file.data(), file.size(), &n) == Status::kOk);
  static PolicyTask task;
  REQUIRE(task.load(file.data(), n) == Status::kOk);
  std::vector<float> pano(policy::kPanoInputs, 4.0f);
  policy::PolicyObservation o;
  o.pano_low_range_m = pano.data();
  o.c_obs.fill(10.0);
  o.c_obs_valid = true;
  const models::VehicleModel model{};
  models::MpcWeights w{};
  aware::test::reset_alloc_counts();
  int steps = 0;
  for (policy::Kernel k : {policy::Kernel::kScalar, policy::Kernel::kAvx2, policy::Kernel::kAvxVnni}) {
    task.set_kernel(k);
    for (int i = 0; i < 50; ++i) {
      CycleGuard guard;
      o.v_world_m_s.x() = 0.02 * i;
      (void)task.step(o, model, models::MpcWeights{}, &w);
      ++steps;
    }
  }
  CHECK(aware::test::alloc_counts().total == 0);
  CHECK(task.stats().inferences == static_cast<std::uint64_t>(steps));
}
