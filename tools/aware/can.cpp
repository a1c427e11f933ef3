// `aware can dump|send`: candump / cansend for our CAN backends (udp multicast, socketcan), so a
// bench can be watched and poked without other tools. Frames use cansend's syntax:
//   123#DEADBEEF         classic, 11-bit id        1F334455#11       29-bit id (8 hex digits)
//   123##1112233         CAN FD: one flags nibble (1 = bit-rate switch, 2 = ESI), then data
//   123#R                remote frame
#include <poll.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "hal/can/open_bus.hpp"
#include "models/can/bus_load.hpp"
#include "models/can/messages.hpp"
#include "tools/aware/cli.hpp"
#include "tools/aware/commands.hpp"

namespace aware::tools {
namespace {

const char* kUsage =
    "usage: aware can dump --can SPEC [--count N] [--timeout SECONDS] [--json]\n"
    "       aware can send --can SPEC FRAME [FRAME ...]\n"
    "       aware can load [--lidar-points N] [--nominal-bitrate B] [--json]\n"
    "  SPEC: udp (python-can's udp_multicast default group 239.74.163.2:43113), udp:GROUP[:PORT[:TTL]],\n"
    "        or socketcan:IFACE. FRAME in cansend syntax: 123#DEADBEEF, 1F334455#11 (29-bit),\n"
    "        123##1AABBCC (CAN FD, flags nibble: 1 = BRS, 2 = ESI), 123#R (remote).\n"
    "  dump prints one line per frame (candump style, or one JSON object per line with --json) and\n"
    "  stops after N frames or when no frame came for SECONDS (default: run until interrupted).\n"
    "  load prints the bus load of the default schedule (models/can/aware.dbc cycle times, LiDAR\n"
    "  scans of N points at 10 Hz in 5 ms sectors, default 3500) at data bit rates of 2 and 5 Mbit/s\n"
    "  (arbitration 1 Mbit/s by default), worst-case bit stuffing.\n";

int can_load(const std::vector<std::string>& args) {
  double lidar_points = 3500, nominal = 1e6;
  bool json = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool v = i + 1 < args.size();
    if (a == "--json") {
      json = true;
    } else if (v && a == "--lidar-points") {
      if (!parse_number("aware can load", a, args[++i], 0, 1e6, &lidar_points)) return 2;
    } else if (v && a == "--nominal-bitrate") {
      if (!parse_number("aware can load", a, args[++i], 1e4, 1e6, &nominal)) return 2;
    } else if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else {
      std::fprintf(stderr, "aware can load: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    }
  }
  namespace mc = models::can;
  struct Row {
    const char* name;
    double per_s;
    mc::FrameTime t;
  };
  std::vector<Row> rows;
  for (const mc::MessageDef* m : mc::kMessages) {
    if (m->period_s <= 0) continue;
    const bool classic = m->id == mc::kHeartbeat.id;  // the heartbeat is a classic frame
    double per_s = 1.0 / m->period_s;
    if (m->id == mc::kHeartbeat.id) per_s *= 2;  // both nodes
    rows.push_back({m->name, per_s, mc::frame_time(m->len, !classic, !classic, false)});
  }
  // LiDAR: 10 scans per second, each in 5 ms sectors (20 per scan, as aware hil-bridge sends them).
  const int n = static_cast<int>(lidar_points);
  constexpr int kSectors = 20;
  const int per = (n + kSectors - 1) / kSectors;
  const double frames_per_scan = n > 0 ? kSectors * mc::frames_for(std::min(per, mc::kMaxSectorPoints)) : 0.0;
  rows.push_back({"LIDAR_BLOCK", 10.0 * frames_per_scan, mc::frame_time(64, true, true, false)});
  const double rates[2] = {2e6, 5e6};
  double total[2] = {0, 0};
  if (!json) {
    std::printf("bus load, arbitration %.0f kbit/s, LiDAR %d points per scan at 10 Hz (%.1f bytes per point on the wire)\n",
                nominal / 1e3, n, n > 0 ? frames_per_scan * 64.0 / n : 0.0);
    std::printf("%-12s %10s %14s %14s\n", "message", "frames/s", "load @2Mbit/s", "load @5Mbit/s");
  } else {
    std::printf("{\"nominal_bitrate\": %.0f, \"lidar_points_per_scan\": %d, \"messages\": {", nominal, n);
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    double load[2];
    for (int k = 0; k < 2; ++k) {
      load[k] = r.per_s * r.t.seconds(nominal, rates[k]);
      total[k] += load[k];
    }
    if (json) {
      std::printf("%s\"%s\": {\"frames_per_s\": %.1f, \"load_2mbit\": %.4f, \"load_5mbit\": %.4f}", i ? ", " : "",
                  r.name, r.per_s, load[0], load[1]);
    } else {
      std::printf("%-12s %10.1f %13.2f%% %13.2f%%\n", r.name, r.per_s, 100 * load[0], 100 * load[1]);
    }
  }
  if (json) {
    std::printf("}, \"total_2mbit\": %.4f, \"total_5mbit\": %.4f}\n", total[0], total[1]);
  } else {
    std::printf("%-12s %10s %13.2f%% %13.2f%%\n", "total", "", 100 * total[0], 100 * total[1]);
  }
  return 0;
}

int hexval(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool parse_frame(const std::string& s, hal::CanFrame* f, std::string* error) {
  *f = hal::CanFrame{};
  const auto hash = s.find('#');
  if (hash == std::string::npos || hash == 0 || (hash != 3 && hash != 8)) {
    *error = "'" + s + "': expected ID#DATA with a 3- or 8-digit hex id";
    return false;
  }
  std::uint32_t id = 0;
  for (std::size_t i = 0; i < hash; ++i) {
    const int v = hexval(s[i]);
    if (v < 0) {
      *error = "'" + s + "': the id is not hex";
      return false;
    }
    id = id * 16 + static_cast<std::uint32_t>(v);
  }
  f->extended = hash == 8;
  if ((!f->extended && id > 0x7FF) || id > 0x1FFFFFFF) {
    *error = "'" + s + "': id out of range";
    return false;
  }
  f->id = id;
  std::size_t p = hash + 1;
  if (p < s.size() && s[p] == 'R') {
    f->remote = true;
    return p + 1 == s.size();
  }
  if (p < s.size() && s[p] == '#') {
    f->fd = true;
    const int flags = p + 1 < s.size() ? hexval(s[p + 1]) : -1;
    if (flags < 0) {
      *error = "'" + s + "': CAN FD needs a flags nibble after ##";
      return false;
    }
    f->brs = (flags & 1) != 0;
    f->esi = (flags & 2) != 0;
    p += 2;
  }
  std::size_t n = 0;
  for (; p < s.size(); p += 2) {
    if (s[p] == '.') {
      --p;
      continue;
    }
    const int hi = hexval(s[p]), lo = p + 1 < s.size() ? hexval(s[p + 1]) : -1;
    if (hi < 0 || lo < 0 || n >= (f->fd ? 64u : 8u)) {
      *error = "'" + s + "': bad data (hex byte pairs, at most 8 classic / 64 FD)";
      return false;
    }
    f->data[n++] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  f->len = static_cast<std::uint8_t>(n);
  if (f->fd && hal::fd_len(f->len) != f->len) {
    *error = "'" + s + "': a CAN FD frame carries 0-8, 12, 16, 20, 24, 32, 48 or 64 bytes";
    return false;
  }
  return true;
}

bool open_bus(const std::string& spec, hal::CanBusStorage* storage, hal::CanBus** bus) {
  char why[256] = "";
  if (hal::open_can_bus(spec.c_str(), storage, bus, why, sizeof(why)) != Status::kOk) {
    std::fprintf(stderr, "aware can: %s\n", why);
    return false;
  }
  return true;
}

}  // namespace

int cmd_can(const std::vector<std::string>& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::fprintf(args.empty() ? stderr : stdout, "%s", kUsage);
    return args.empty() ? 2 : 0;
  }
  const std::string verb = args[0];
  if (verb == "load") return can_load(std::vector<std::string>(args.begin() + 1, args.end()));
  std::string spec;
  double count = 0, timeout = 0;
  bool json = false;
  std::vector<std::string> frames;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    const bool v = i + 1 < args.size();
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else if (a == "--json") {
      json = true;
    } else if (v && a == "--can") {
      spec = args[++i];
    } else if (v && a == "--count") {
      if (!parse_number("aware can", a, args[++i], 1, 1e12, &count)) return 2;
    } else if (v && a == "--timeout") {
      if (!parse_number("aware can", a, args[++i], 0.001, 1e6, &timeout)) return 2;
    } else if (verb == "send" && a.rfind("--", 0) != 0) {
      frames.push_back(a);
    } else {
      std::fprintf(stderr, "aware can: unknown or incomplete option '%s'\n", a.c_str());
      return 2;
    }
  }
  if (spec.empty()) {
    std::fprintf(stderr, "aware can: --can SPEC is required (udp, udp:GROUP:PORT, socketcan:IFACE)\n");
    return 2;
  }
  if (verb != "dump" && verb != "send") {
    std::fprintf(stderr, "aware can: unknown verb '%s' (dump, send)\n", verb.c_str());
    return 2;
  }
  std::vector<hal::CanFrame> out;
  for (const auto& s : frames) {
    hal::CanFrame f;
    std::string error;
    if (!parse_frame(s, &f, &error)) {
      std::fprintf(stderr, "aware can send: %s\n", error.c_str());
      return 2;
    }
    out.push_back(f);
  }
  if (verb == "send" && out.empty()) {
    std::fprintf(stderr, "aware can send: no frames given\n");
    return 2;
  }
  static hal::CanBusStorage storage;
  hal::CanBus* bus = nullptr;
  if (!open_bus(spec, &storage, &bus)) return 2;
  if (verb == "send") {
    for (const auto& f : out) {
      if (bus->send(f) != Status::kOk) {
        std::fprintf(stderr, "aware can send: the bus refused frame %03X\n", f.id);
        return 1;
      }
    }
    return 0;
  }
  std::fprintf(stderr, "aware can dump: listening on %s\n", spec.c_str());
  std::uint64_t got = 0;
  auto last = std::chrono::steady_clock::now();
  for (;;) {
    pollfd p{bus->fd(), POLLIN, 0};
    (void)::poll(&p, 1, 50);
    hal::CanFrame f;
    while (bus->receive(&f) == Status::kOk) {
      last = std::chrono::steady_clock::now();
      ++got;
      if (json) {
        std::printf("{\"id\": %u, \"extended\": %s, \"fd\": %s, \"brs\": %s, \"esi\": %s, \"remote\": %s, "
                    "\"error\": %s, \"len\": %u, \"data\": \"",
                    f.id, f.extended ? "true" : "false", f.fd ? "true" : "false", f.brs ? "true" : "false",
                    f.esi ? "true" : "false", f.remote ? "true" : "false", f.error ? "true" : "false", f.len);
        for (int i = 0; i < f.len; ++i) std::printf("%02x", f.data[static_cast<std::size_t>(i)]);
        std::printf("\", \"rx_time_s\": %.9f}\n", f.rx_time.ns * 1e-9);
      } else {
        std::printf("%s  %*s%X   [%02u] ", bus->name(), f.extended ? 0 : 5, "", f.id, f.len);
        for (int i = 0; i < f.len; ++i) std::printf(" %02X", f.data[static_cast<std::size_t>(i)]);
        std::printf("%s%s\n", f.fd ? (f.brs ? "  FD BRS" : "  FD") : "", f.remote ? "  remote" : "");
      }
      std::fflush(stdout);
      if (count > 0 && got >= static_cast<std::uint64_t>(count)) return 0;
    }
    if (timeout > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - last).count() > timeout) {
      std::fprintf(stderr, "aware can dump: no frame for %.1f s, %llu received, %llu malformed\n", timeout,
                   static_cast<unsigned long long>(got), static_cast<unsigned long long>(bus->stats().rx_malformed));
      return count > 0 ? 1 : 0;
    }
  }
}

}  // namespace aware::tools
