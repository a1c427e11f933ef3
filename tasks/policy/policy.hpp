// The policy task (paper, "RL-based Adaptive Parameter Tuning"): every major frame it encodes the
// state; every hold_frames frames (the file's action map) it runs the quantized actor and maps its
// five actions to MPC weights (paper's "Action Space"), which hold until the next decision.
// Without a loaded policy, or when a load failed, the weights are the static ones and the status
// says so.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/status.hpp"
#include "models/vehicle.hpp"
#include "tasks/policy/mlp.hpp"
#include "tasks/policy/policy_file.hpp"
#include "tasks/policy/state_encoding.hpp"
#include "tasks/policy/weight_rule.hpp"

namespace aware::tasks {

struct PolicyStats {
  std::uint64_t inferences = 0;
  std::uint64_t fallback_frames = 0;     // static weights used (no policy, or a bad inference)
  std::uint64_t nonfinite_inputs = 0;    // replaced by the state encoding
  std::uint64_t corrected_actions = 0;   // clipped or NaN actions (weights_from_actions)
  std::uint64_t held_frames = 0;         // frames that kept the last decision's weights
  Status load_status = Status::kEmpty;   // kEmpty: none loaded yet
  const char* load_error = "";           // reason of the last failed load (static string)
};

// Where actions come from while training (tools/train): the trainer's float network, called with
// the encoded state. A plain function pointer and context: no heap, no RTTI in the cycle. Returns
// false when it has no action (the static weights are used).
struct ActionSource {
  bool (*act)(void* ctx, const policy::PolicyInput& in, std::array<double, policy::kActions>* actions) = nullptr;
  void* ctx = nullptr;
};

class PolicyTask {
 public:
  // Decodes a policy file image; on failure keeps running on the static weights.
  Status load(const std::uint8_t* bytes, std::size_t n);
  bool loaded() const { return loaded_; }
  void unload() {
    loaded_ = false;
    hold_left_ = 0;
  }
  void set_kernel(policy::Kernel k) { net_.set_kernel(k); }
  policy::Kernel kernel() const { return net_.kernel(); }

  // kOk: weights from the policy (this frame's decision or the one held); kSkipped: no policy,
  // `fallback` copied; kDegraded: inputs were replaced or actions clipped (weights still from the
  // policy).
  Status step(const policy::PolicyObservation& obs, const models::VehicleModel& model,
              const models::MpcWeights& fallback, models::MpcWeights* out);

  // As step(), with the actions from `src` instead of the int8 network (training).
  Status step_from(const ActionSource& src, const policy::PolicyObservation& obs, const models::VehicleModel& model,
                   const models::MpcWeights& fallback, models::MpcWeights* out);

  const PolicyStats& stats() const { return stats_; }
  const std::array<double, policy::kActions>& last_actions() const { return actions_; }
  const policy::PolicyInput& last_input() const { return input_; }  // for recording states
  const policy::StateEncoding& encoding() const { return enc_; }
  const policy::QuantPolicy& network() const { return q_; }

 private:
  policy::QuantPolicy q_{};
  policy::StateEncoding enc_{};
  policy::Int8Policy net_{};
  policy::PolicyInput input_{};
  std::array<double, policy::kActions> actions_{};
  PolicyStats stats_{};
  bool loaded_ = false;
  int hold_left_ = 0;  // frames the last decision still holds
  models::MpcWeights held_{};
  Status held_status_ = Status::kOk;

  bool hold(models::MpcWeights* out);
  Status decided(Status st, const models::MpcWeights& w);
  Status apply_actions(Status prior, const models::MpcWeights& fallback, models::MpcWeights* out);
};

}  // namespace aware::tasks
