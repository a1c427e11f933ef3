// CAN bus HAL: one interface, two backends (SocketCAN, and UDP multicast in python-can's wire
// format). Non-blocking, no heap after open(), status codes, counters for everything dropped.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/status.hpp"
#include "core/time.hpp"

namespace aware::hal {

// Valid CAN FD payload lengths and their DLC codes.
inline constexpr std::array<std::uint8_t, 16> kDlcToLen{0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
constexpr std::uint8_t dlc_of_len(std::uint8_t len) {
  for (std::uint8_t d = 0; d < 16; ++d)
    if (kDlcToLen[d] >= len) return d;
  return 15;
}
// The smallest valid frame length that holds `len` bytes (CAN FD pads to 12, 16, 20, ...).
constexpr std::uint8_t fd_len(std::uint8_t len) { return kDlcToLen[dlc_of_len(len)]; }

struct CanFrame {
  std::uint32_t id = 0;           // 11 or 29 bits
  bool extended = false;
  bool fd = false;
  bool brs = false;               // bit-rate switch (FD data phase)
  bool esi = false;               // error state indicator
  bool remote = false;
  bool error = false;             // an error frame (id carries the error class)
  std::uint8_t len = 0;           // payload bytes (<= 8 classic, <= 64 FD, a valid FD length)
  std::array<std::uint8_t, 64> data{};
  TimeNs rx_time;                 // receive timestamp (kernel where available), monotonic clock
};

struct CanStats {
  std::uint64_t tx = 0, rx = 0;
  std::uint64_t tx_dropped = 0;     // socket buffer full (EAGAIN) or send error
  std::uint64_t rx_malformed = 0;   // datagrams / frames that did not decode
  std::uint64_t rx_filtered = 0;    // not matching the acceptance filters
  std::uint64_t rx_error_frames = 0;
  std::uint64_t rx_own = 0;         // our own frames looped back (UDP multicast), skipped
};

// Acceptance filter as SocketCAN's: a frame passes if (id & mask) == (filter_id & mask).
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
};
inline constexpr int kMaxCanFilters = 16;

class CanBus {
 public:
  virtual ~CanBus() = default;
  // kOk, or kWouldBlock-like kOverflow when the OS buffer is full (counted), kInvalidArgument for
  // a frame the bus cannot carry (e.g. FD on a classic bus), kIoError.
  virtual Status send(const CanFrame& f) = 0;
  // kOk with a frame, kEmpty when nothing is waiting (never blocks).
  virtual Status receive(CanFrame* f) = 0;
  // Up to kMaxCanFilters; none = accept everything.
  virtual Status set_filters(const CanFilter* filters, int n) = 0;
  virtual int fd() const = 0;  // for poll()
  virtual const CanStats& stats() const = 0;
  virtual const char* name() const = 0;
};

}  // namespace aware::hal
