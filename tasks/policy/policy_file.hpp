// The policy file (models/policy/*.int8) and the float checkpoint (*.f32) the trainer writes and
// the quantizer reads. Little-endian, versioned, checksummed:
//
//   magic "AWAREPOL" | u16 version (2) | u16 kind (1 int8 weights / 16x8, 2 float32)
//   u32 total bytes (including the CRC) | u32 layers (5)
//   per layer: u32 in, u32 out, u8 activation, u8 input bits (8 or 16), u16 0
//   StateEncoding: 8 x f32 (see state_encoding.hpp)
//   ActionMap: f64 w_min[5], f64 w_max[5] (lambda_p, _v, _a, _yaw_rate, _obs), u8 log scale,
//              u8 0, u16 hold frames
//
// Version 1 (before 2026-12-24: 20 state inputs, linear actions, no hold) is refused with a reason.
//   per layer, kind 1: f32 in_scale, i32 in_zp, f32 out_scale, i32 out_zp, f32 w_scale[out],
//                      i32 bias[out], i8 w[out * in] (row-major, unpadded)
//              kind 2: f32 w[out * in], f32 b[out]
//   u32 CRC-32 (IEEE) of every byte before it
//
// The decoder checks every field against this build's network (dimensions, activations) and
// rejects a mismatch with a reason; it needs no heap.
#pragma once

#include <cstddef>
#include <cstdint>

#include "core/status.hpp"
#include "tasks/policy/mlp.hpp"
#include "tasks/policy/state_encoding.hpp"

namespace aware::tasks::policy {

inline constexpr std::uint16_t kPolicyFileVersion = 2;
enum class PolicyFileKind : std::uint16_t { kQuant16x8 = 1, kFloat32 = 2 };

namespace detail {
inline constexpr std::size_t kHeaderBytes = 8 + 2 + 2 + 4 + 4 + 5 * 12 + 8 * 4 + 2 * 5 * 8 + 4;
constexpr std::size_t quant_layer_bytes(std::size_t in, std::size_t out) { return 16 + out * 8 + out * in; }
constexpr std::size_t float_layer_bytes(std::size_t in, std::size_t out) { return 4 * (out * in + out); }
}  // namespace detail

inline constexpr std::size_t kQuantFileBytes =
    detail::kHeaderBytes + detail::quant_layer_bytes(kPanoInputs, kEncoderOut) +
    detail::quant_layer_bytes(kEncoderOut + kStateInputs, 256) + detail::quant_layer_bytes(256, 256) +
    detail::quant_layer_bytes(256, 128) + detail::quant_layer_bytes(128, kActions) + 4;
inline constexpr std::size_t kFloatFileBytes =
    detail::kHeaderBytes + detail::float_layer_bytes(kPanoInputs, kEncoderOut) +
    detail::float_layer_bytes(kEncoderOut + kStateInputs, 256) + detail::float_layer_bytes(256, 256) +
    detail::float_layer_bytes(256, 128) + detail::float_layer_bytes(128, kActions) + 4;

// Writes into `buf` (at least k*FileBytes); returns kOverflow if it is too small.
Status encode_policy(const QuantPolicy& q, const StateEncoding& enc, std::uint8_t* buf, std::size_t cap,
                     std::size_t* written);
Status encode_policy(const FloatPolicy& f, const StateEncoding& enc, std::uint8_t* buf, std::size_t cap,
                     std::size_t* written);

// kCorrupt (magic, length, CRC, non-finite scales) or kInvalidArgument (version, kind or network
// shape differ from this build) with a static reason string; on success the policy is complete
// (requantisation multipliers and row sums recomputed).
Status decode_policy(const std::uint8_t* buf, std::size_t n, QuantPolicy* q, StateEncoding* enc, const char** why);
Status decode_policy(const std::uint8_t* buf, std::size_t n, FloatPolicy* f, StateEncoding* enc, const char** why);

}  // namespace aware::tasks::policy
