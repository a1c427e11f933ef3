#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

#include "hal/can/open_bus.hpp"
#include "hal/can/socketcan.hpp"
#include "hal/can/udp_multicast.hpp"

namespace aware::hal {

Status open_can_bus(const char* spec, CanBusStorage* storage, CanBus** out, char* why, std::size_t why_len) {
  *out = nullptr;
  storage->reset();
  if (std::strncmp(spec, "socketcan:", 10) == 0) {
    auto* bus = storage->emplace_socketcan();
    const Status st = bus->open(spec + 10, true, why, why_len);
    if (st != Status::kOk) {
      storage->reset();
      return st;
    }
    *out = bus;
    return Status::kOk;
  }
  if (std::strcmp(spec, "udp") == 0 || std::strncmp(spec, "udp:", 4) == 0) {
    char group[128];
    std::snprintf(group, sizeof(group), "%s", kUdpDefaultGroup);
    long port = kUdpDefaultPort, ttl = 1;
    if (spec[3] == ':') {
      // udp:GROUP[:PORT[:TTL]]
      char tmp[128];
      std::snprintf(tmp, sizeof(tmp), "%s", spec + 4);
      char* p = std::strchr(tmp, ':');
      if (p != nullptr) *p++ = '\0';
      if (tmp[0] != '\0') std::snprintf(group, sizeof(group), "%s", tmp);
      if (p != nullptr) {
        char* q = std::strchr(p, ':');
        if (q != nullptr) *q++ = '\0';
        char* end = nullptr;
        port = std::strtol(p, &end, 10);
        if (*p == '\0' || *end != '\0' || port <= 0 || port > 65535) {
          std::snprintf(why, why_len, "%s: the port must be 1..65535", spec);
          return Status::kInvalidArgument;
        }
        if (q != nullptr) {
          ttl = std::strtol(q, &end, 10);
          if (*q == '\0' || *end != '\0' || ttl < 0 || ttl > 255) {
            std::snprintf(why, why_len, "%s: the TTL must be 0..255", spec);
            return Status::kInvalidArgument;
          }
        }
      }
    }
    auto* bus = storage->emplace_udp();
    const Status st = bus->open(group, static_cast<std::uint16_t>(port), static_cast<int>(ttl), why, why_len);
    if (st != Status::kOk) {
      storage->reset();
      return st;
    }
    *out = bus;
    return Status::kOk;
  }
  std::snprintf(why, why_len, "unknown CAN bus '%s' (udp[:GROUP[:PORT[:TTL]]] or socketcan:IFACE)", spec);
  return Status::kInvalidArgument;
}

}  // namespace aware::hal
