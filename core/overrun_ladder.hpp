// The overrun ladder: a frame that misses its deadline degrades the next frames step by step
// instead of crashing. Levels are reached at configured counts of consecutive misses and left
// after a configured count of consecutive clean frames.
#pragma once

#include <cstdint>

namespace aware {

enum class Mode : std::uint8_t {
  kNominal = 0,
  kSkipOptional,  // optional tasks (policy inference, corridor rebuild) are skipped; their last outputs hold
  kReuseOutputs,  // also: reusable tasks run their cheap fallback (e.g. MPC shifts the previous plan)
  kSafe,          // as kReuseOutputs, and the vehicle holds position with zero yaw rate
};

constexpr const char* to_string(Mode m) {
  switch (m) {
    case Mode::kNominal: return "nominal";
    case Mode::kSkipOptional: return "skip-optional";
    case Mode::kReuseOutputs: return "reuse-outputs";
    case Mode::kSafe: return "safe";
  }
  return "unknown";
}

struct LadderConfig {
  std::uint32_t skip_after_misses = 1;     // consecutive misses that skip optional work
  std::uint32_t reuse_after_misses = 2;    // ... that make reusable tasks fall back
  std::uint32_t safe_after_misses = 3;     // K: ... that enter safe mode
  std::uint32_t recover_after_clean = 10;  // M: consecutive clean frames that return to nominal
};

class OverrunLadder {
 public:
  constexpr explicit OverrunLadder(const LadderConfig& cfg = {}) : cfg_(cfg) {}

  // Feeds the outcome of one major frame; returns the mode for the next frame.
  constexpr Mode on_frame(bool missed) {
    if (missed) {
      ++consecutive_misses_;
      consecutive_clean_ = 0;
      const Mode target = level_for(consecutive_misses_);
      if (target > mode_) mode_ = target;
      if (mode_ == Mode::kSafe && !safe_latched_) {
        safe_latched_ = true;
        ++safe_entries_;
      }
    } else {
      consecutive_misses_ = 0;
      ++consecutive_clean_;
      if (mode_ != Mode::kNominal && consecutive_clean_ >= cfg_.recover_after_clean) {
        mode_ = Mode::kNominal;
        safe_latched_ = false;
        ++recoveries_;
      }
    }
    return mode_;
  }

  constexpr Mode mode() const { return mode_; }
  constexpr std::uint32_t consecutive_misses() const { return consecutive_misses_; }
  constexpr std::uint32_t consecutive_clean() const { return consecutive_clean_; }
  constexpr std::uint64_t safe_entries() const { return safe_entries_; }
  constexpr std::uint64_t recoveries() const { return recoveries_; }
  constexpr const LadderConfig& config() const { return cfg_; }

 private:
  constexpr Mode level_for(std::uint32_t misses) const {
    if (misses >= cfg_.safe_after_misses) return Mode::kSafe;
    if (misses >= cfg_.reuse_after_misses) return Mode::kReuseOutputs;
    if (misses >= cfg_.skip_after_misses) return Mode::kSkipOptional;
    return Mode::kNominal;
  }

  LadderConfig cfg_;
  Mode mode_ = Mode::kNominal;
  std::uint32_t consecutive_misses_ = 0;
  std::uint32_t consecutive_clean_ = 0;
  std::uint64_t safe_entries_ = 0;
  std::uint64_t recoveries_ = 0;
  bool safe_latched_ = false;
};

}  // namespace aware
