// Status codes returned everywhere in the cycle path (no exceptions there).
#pragma once

#include <cstdint>

namespace aware {

enum class Status : std::uint8_t {
  kOk = 0,
  kOverflow,          // a fixed capacity was exceeded; the call had a defined effect (rejected or dropped oldest)
  kEmpty,             // nothing to read
  kInvalidArgument,   // out-of-range or inconsistent input
  kNotFinite,         // NaN or Inf in the input
  kTimeout,           // a deadline or staleness limit passed
  kStale,             // input older than its timeout
  kOutOfOrder,        // a timestamp went backwards
  kIterationCap,      // an iterative method stopped at its cap before its tolerance
  kNumericalFailure,  // factorisation or step failed
  kSkipped,           // deliberately not run (overrun ladder)
  kDegraded,          // ran, but produced a fallback result
  kUnavailable,       // resource missing on this platform (e.g. no AF_CAN)
  kCorrupt,           // bad checksum, magic or length
  kIoError,           // an operating-system call failed
};

constexpr const char* to_string(Status s) {
  switch (s) {
    case Status::kOk: return "ok";
    case Status::kOverflow: return "overflow";
    case Status::kEmpty: return "empty";
    case Status::kInvalidArgument: return "invalid-argument";
    case Status::kNotFinite: return "not-finite";
    case Status::kTimeout: return "timeout";
    case Status::kStale: return "stale";
    case Status::kOutOfOrder: return "out-of-order";
    case Status::kIterationCap: return "iteration-cap";
    case Status::kNumericalFailure: return "numerical-failure";
    case Status::kSkipped: return "skipped";
    case Status::kDegraded: return "degraded";
    case Status::kUnavailable: return "unavailable";
    case Status::kCorrupt: return "corrupt";
    case Status::kIoError: return "io-error";
  }
  return "unknown";
}

constexpr bool ok(Status s) { return s == Status::kOk; }

}  // namespace aware
