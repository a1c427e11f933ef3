// SocketCAN backend (Linux CAN_RAW): classic and FD frames, acceptance filters in the kernel,
// error frames, kernel receive timestamps, non-blocking. Where the kernel has no AF_CAN, open()
// fails with a clear message and kUnavailable.
#pragma once

#include <cstddef>

#include "hal/can/can_bus.hpp"

namespace aware::hal {

class SocketCanBus final : public CanBus {
 public:
  SocketCanBus() = default;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;
  ~SocketCanBus() override { close(); }

  // fd: enable CAN FD frames (the interface must be configured for FD, e.g.
  // `ip link set can0 type can bitrate 1000000 dbitrate 5000000 fd on`).
  Status open(const char* iface, bool fd, char* why, std::size_t why_len);
  void close();

  Status send(const CanFrame& f) override;
  Status receive(CanFrame* f) override;
  Status set_filters(const CanFilter* filters, int n) override;
  int fd() const override { return fd_; }
  const CanStats& stats() const override { return stats_; }
  const char* name() const override { return "socketcan"; }

  // True where socket(AF_CAN) works (tests skip otherwise).
  static bool available();

 private:
  int fd_ = -1;
  bool fd_frames_ = false;
  CanStats stats_{};
};

}  // namespace aware::hal
