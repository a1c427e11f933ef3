// Opens a CAN bus from a command-line spec into static storage (no heap):
//   udp                      python-can's default IPv4 group 239.74.163.2, port 43113, TTL 1
//   udp:GROUP[:PORT[:TTL]]   another group, port or TTL
//   socketcan:IFACE          Linux SocketCAN (CAN FD enabled)
#pragma once

#include <cstddef>
#include <new>
#include <variant>

#include "hal/can/socketcan.hpp"
#include "hal/can/udp_multicast.hpp"

namespace aware::hal {

// Holds whichever backend was opened.
class CanBusStorage {
 public:
  void reset() { v_.template emplace<std::monostate>(); }
  SocketCanBus* emplace_socketcan() { return &v_.template emplace<SocketCanBus>(); }
  UdpMulticastBus* emplace_udp() { return &v_.template emplace<UdpMulticastBus>(); }

 private:
  std::variant<std::monostate, SocketCanBus, UdpMulticastBus> v_;
};

Status open_can_bus(const char* spec, CanBusStorage* storage, CanBus** out, char* why, std::size_t why_len);

}  // namespace aware::hal
