// CAN over UDP multicast in python-can's `udp_multicast` wire format: one msgpack map per frame
// with exactly the keys python-can packs (timestamp, arbitration_id, is_extended_id,
// is_remote_frame, is_error_frame, channel, dlc, data, is_fd, bitrate_switch,
// error_state_indicator), so Debian's python3-can tools (can.logger, can.player, can.viewer with
// -i udp_multicast) join the same bus. Encoded and decoded with msgpack-cxx. IPv4 groups; the
// default is python-can's DEFAULT_GROUP_IPv4 and port.
//
// A bench and HIL transport: decoding uses msgpack-cxx's parser, whose parse stack may allocate
// per datagram, so boards poll it outside the executive's cycles. Flight uses SocketCAN.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/can/can_bus.hpp"

namespace aware::hal {

inline constexpr const char* kUdpDefaultGroup = "239.74.163.2";
inline constexpr std::uint16_t kUdpDefaultPort = 43113;
inline constexpr std::size_t kUdpMaxDatagram = 512;  // a 64-byte FD frame packs to about 200

// Wire format on its own (tests, fuzzing): frame <-> one msgpack map.
Status udp_encode_frame(const CanFrame& f, double timestamp_s, std::uint8_t* buf, std::size_t cap, std::size_t* n);
Status udp_decode_frame(const std::uint8_t* buf, std::size_t n, CanFrame* f, double* timestamp_s);
// The frame's arbitration id without decoding the rest (false: not found; decode it).
bool udp_peek_id(const std::uint8_t* buf, std::size_t n, std::uint32_t* id);

class UdpMulticastBus final : public CanBus {
 public:
  UdpMulticastBus() = default;
  UdpMulticastBus(const UdpMulticastBus&) = delete;
  UdpMulticastBus& operator=(const UdpMulticastBus&) = delete;
  ~UdpMulticastBus() override { close(); }

  // ttl 1 keeps the bus on the local network (python-can's default hop limit is 1 as well).
  Status open(const char* group, std::uint16_t port, int ttl, char* why, std::size_t why_len);
  void close();

  Status send(const CanFrame& f) override;
  Status receive(CanFrame* f) override;
  Status set_filters(const CanFilter* filters, int n) override;
  int fd() const override { return fd_; }
  const CanStats& stats() const override { return stats_; }
  const char* name() const override { return "udp_multicast"; }

 private:
  bool pass(std::uint32_t id) const;
  int fd_ = -1, tx_fd_ = -1;
  std::uint16_t tx_port_ = 0;
  std::uint8_t group_addr_[16]{};  // sockaddr_in, stored raw so this header needs no socket headers
  CanStats stats_{};
  CanFilter filters_[kMaxCanFilters]{};
  int n_filters_ = 0;
  std::uint8_t tx_buf_[kUdpMaxDatagram]{};
  std::uint8_t rx_buf_[kUdpMaxDatagram + 1]{};
};

}  // namespace aware::hal
