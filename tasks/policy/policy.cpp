#include "tasks/policy/policy.hpp"

#include <cmath>

#include "tasks/mpc/mpc.hpp"

namespace aware::tasks {

Status PolicyTask::load(const std::uint8_t* bytes, std::size_t n) {
  const char* why = "";
  policy::StateEncoding enc{};
  // Decode into the live network only on success: a bad file must not leave half a policy.
  static policy::QuantPolicy staging;  // 0.5 MB: static, not on the stack
  const Status st = bytes == nullptr ? Status::kInvalidArgument : policy::decode_policy(bytes, n, &staging, &enc, &why);
  stats_.load_status = st;
  if (st != Status::kOk) {
    stats_.load_error = bytes == nullptr ? "no policy data" : why;
    return st;
  }
  q_ = staging;
  enc_ = enc;
  loaded_ = true;
  hold_left_ = 0;
  stats_.load_error = "";
  return Status::kOk;
}

Status PolicyTask::step(const policy::PolicyObservation& obs, const models::VehicleModel& /*model: the file carries its bounds*/,
                        const models::MpcWeights& fallback, models::MpcWeights* out) {
  // Encoded even without a policy, so flights with any method can record training and
  // calibration states.
  const Status enc_st = policy::encode_state(enc_, obs, &input_, &stats_.nonfinite_inputs);
  if (!loaded_) {
    *out = fallback;
    ++stats_.fallback_frames;
    return Status::kSkipped;
  }
  if (hold(out)) return held_status_;
  const Status net_st = net_.infer(q_, input_, &actions_);
  ++stats_.inferences;
  const Status st =
      apply_actions(enc_st == Status::kOk && net_st == Status::kOk ? Status::kOk : Status::kDegraded, fallback, out);
  return decided(st, *out);
}

bool PolicyTask::hold(models::MpcWeights* out) {
  if (hold_left_ <= 0) return false;
  --hold_left_;
  ++stats_.held_frames;
  *out = held_;
  return true;
}

Status PolicyTask::decided(Status st, const models::MpcWeights& w) {
  held_ = w;
  held_status_ = st;
  hold_left_ = enc_.action.hold_frames - 1;
  return st;
}

Status PolicyTask::step_from(const ActionSource& src, const policy::PolicyObservation& obs,
                             const models::VehicleModel& /*model*/, const models::MpcWeights& fallback,
                             models::MpcWeights* out) {
  const Status enc_st = policy::encode_state(enc_, obs, &input_, &stats_.nonfinite_inputs);
  if (hold(out)) return held_status_;
  if (src.act == nullptr || !src.act(src.ctx, input_, &actions_)) {
    *out = fallback;
    ++stats_.fallback_frames;
    return Status::kSkipped;
  }
  ++stats_.inferences;
  return decided(apply_actions(enc_st, fallback, out), *out);
}

Status PolicyTask::apply_actions(Status prior, const models::MpcWeights& fallback, models::MpcWeights* out) {
  // The file's action map, not this build's model bounds: the network acts as it was trained.
  const policy::ActionMap& m = enc_.action;
  models::MpcWeights w{};
  const int corrected = weights_from_actions(actions_, m.w_min, m.w_max, &w, m.log_scale);
  stats_.corrected_actions += static_cast<std::uint64_t>(corrected);
  const bool finite = std::isfinite(w.lambda_p) && std::isfinite(w.lambda_v) && std::isfinite(w.lambda_a) &&
                      std::isfinite(w.lambda_yaw_rate) && std::isfinite(w.lambda_obs);
  if (!finite) {
    *out = fallback;
    ++stats_.fallback_frames;
    return Status::kDegraded;
  }
  *out = w;
  return prior == Status::kOk && corrected == 0 ? Status::kOk : Status::kDegraded;
}

}  // namespace aware::tasks
