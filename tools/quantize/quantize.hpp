// Post-training quantisation of the policy (tools side, may allocate): float checkpoint in, int8
// QuantPolicy out, calibrated on recorded or generated states.
//
// Per layer, in order: activation range from the calibration states as the int8 network so far
// sees them (MSE-optimal clipping of the ReLU ranges), then the weights by GPTQ (Frantar et al.
// 2023: columns rounded one at a time, the rounding error pushed onto the columns not yet rounded
// through the inverse Hessian of the layer inputs), then bias correction (the mean pre-activation
// error over the calibration states moved into the bias). Round-to-nearest is an option, for
// comparison.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "tasks/policy/mlp.hpp"

namespace aware::tools::quantize {

using tasks::policy::FloatPolicy;
using tasks::policy::kActions;
using tasks::policy::PolicyInput;
using tasks::policy::QuantPolicy;

// Every activation of the float network for one input.
struct FloatActivations {
  std::array<double, tasks::policy::kPanoInputs> pano{};
  std::array<double, tasks::policy::kEncoderOut + tasks::policy::kStateInputs> cat{};
  std::array<double, 256> h1{}, h2{};
  std::array<double, 128> h3{};
  std::array<double, kActions> out{};
};

// Float reference forward pass (double accumulation).
void forward_float(const FloatPolicy& p, const PolicyInput& in, FloatActivations* a);
std::array<double, kActions> forward_float(const FloatPolicy& p, const PolicyInput& in);

enum class WeightRounding { kNearest, kGptq };

struct QuantizeOptions {
  WeightRounding rounding = WeightRounding::kGptq;
  bool bias_correction = true;
  bool mse_ranges = true;     // false: the calibration maxima
  double gptq_damp = 0.01;    // Hessian damping, fraction of its mean diagonal
  // ReLU ranges are widened by this factor over the calibration: states in flight go beyond the
  // calibration set, and 16-bit activations can spare the resolution.
  double range_margin = 2.0;
};

struct LayerReport {
  std::string name;
  int in = 0, out = 0;
  double out_scale = 0.0;
  double pre_rms_err = 0.0;  // RMS of (int8 - float) pre-activations over the calibration states
  double pre_rms = 0.0;      // RMS of the float pre-activations
};

struct ErrorReport {
  int states = 0;
  double max_abs_err = 0.0, mean_abs_err = 0.0, p99_abs_err = 0.0;  // on the actions, all five
  std::array<double, kActions> max_abs_err_per_action{};
};

// Why a calibration set cannot calibrate (fewer than kMinCalibrationStates states, non-finite
// values, all zero, or all alike), or nullptr.
inline constexpr std::size_t kMinCalibrationStates = 16;
const char* degenerate_calibration(const std::vector<PolicyInput>& calib);

// Quantizes `fp` with `calib` (not degenerate_calibration). Returns false with a one-line reason.
bool quantize_policy(const FloatPolicy& fp, const std::vector<PolicyInput>& calib, const QuantizeOptions& opt,
                     QuantPolicy* out, std::vector<LayerReport>* layers, std::string* error);

// Int8 (scalar kernel) against float on `states`.
ErrorReport evaluate(const FloatPolicy& fp, const QuantPolicy& qp, const std::vector<PolicyInput>& states);

// Random Glorot-uniform networks and synthetic states shaped like the task's (tests, benchmarks,
// and `aware quantize --random` to try the tool without a checkpoint).
void random_policy(unsigned seed, FloatPolicy* p);
std::vector<PolicyInput> synthetic_states(unsigned seed, int n);

}  // namespace aware::tools::quantize
