// CAN HAL: the UDP multicast wire format (round trip, malformed datagrams), two buses on one
// group exchanging frames with filters and own-loopback skipping, and SocketCAN failing clearly
// where the kernel has no AF_CAN.
#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "support/skip.hpp"
#include "hal/can/open_bus.hpp"

using namespace aware;
using namespace aware::hal;

namespace {
CanFrame fd_frame(std::uint32_t id, std::uint8_t len) {
  CanFrame f;
  f.id = id;
  f.fd = true;
  f.brs = true;
  f.len = len;
  for (int i = 0; i < len; ++i) f.data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i * 7 + 1);
  return f;
}

bool same(const CanFrame& a, const CanFrame& b) {
  return a.id == b.id && a.extended == b.extended && a.fd == b.fd && a.brs == b.brs && a.esi == b.esi &&
         a.remote == b.remote && a.error == b.error && a.len == b.len &&
         std::memcmp(a.data.data(), b.data.data(), a.len) == 0;
}

// Receives one frame within `ms`, polling.
Status receive_within(CanBus* bus, CanFrame* f, int ms) {
  for (int t = 0; t < ms; t += 10) {
    if (bus->receive(f) == Status::kOk) return Status::kOk;
    pollfd p{bus->fd(), POLLIN, 0};
    (void)::poll(&p, 1, 10);
  }
  return bus->receive(f);
}
}  // namespace

TEST_CASE("UDP wire format: every kind of frame round-trips", "[unit]") {
  std::uint8_t buf[kUdpMaxDatagram];
  for (std::uint8_t len : {0, 1, 8, 12, 20, 48, 64}) {
    CanFrame f = fd_frame(0x123, len), g;
    f.esi = len == 12;
    std::size_t n = 0;
    REQUIRE(udp_encode_frame(f, 1234.5, buf, sizeof(buf), &n) == Status::kOk);
    double ts = 0;
    REQUIRE(udp_decode_frame(buf, n, &g, &ts) == Status::kOk);
    CHECK(same(f, g));
    CHECK(ts == 1234.5);
  }
  CanFrame ext;
  ext.id = 0x1F334455;
  ext.extended = true;
  ext.len = 3;
  CanFrame remote;
  remote.id = 0x7FF;
  remote.remote = true;
  for (const CanFrame& f : {ext, remote}) {
    CanFrame g;
    std::size_t n = 0;
    REQUIRE(udp_encode_frame(f, 0.0, buf, sizeof(buf), &n) == Status::kOk);
    REQUIRE(udp_decode_frame(buf, n, &g, nullptr) == Status::kOk);
    CHECK(same(f, g));
  }
  // Frames the bus cannot carry are refused at encode.
  CanFrame bad = fd_frame(0x10, 13);  // not a CAN FD length
  std::size_t n = 0;
  CHECK(udp_encode_frame(bad, 0, buf, sizeof(buf), &n) == Status::kInvalidArgument);
  bad.fd = false;
  bad.len = 9;
  CHECK(udp_encode_frame(bad, 0, buf, sizeof(buf), &n) == Status::kInvalidArgument);
  CHECK(udp_encode_frame(fd_frame(0x10, 64), 0, buf, 20, &n) == Status::kOverflow);
}

TEST_CASE("UDP wire format: the id peeked before the decode is the decoded one", "[unit]") {
  std::mt19937 rng(11);
  for (const std::uint32_t id : {0x0u, 0x30u, 0x7Fu, 0x80u, 0xFFu, 0x100u, 0x7FFu, 0x1234u, 0x1FFFFFFFu}) {
    for (int k = 0; k < 50; ++k) {
      CanFrame f;
      f.id = id;
      f.extended = id > 0x7FF;
      f.fd = true;
      f.len = 64;
      for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());  // data may hold anything, the key too
      std::uint8_t buf[512];
      std::size_t n = 0;
      REQUIRE(udp_encode_frame(f, 1234.5 + k, buf, sizeof(buf), &n) == Status::kOk);
      std::uint32_t peeked = 0;
      REQUIRE(udp_peek_id(buf, n, &peeked));
      CHECK(peeked == id);
    }
  }
  // The frames python-can packed (the fuzz corpus): where the peek finds an id it is the decoded one.
  int checked = 0;
  for (const auto& e : std::filesystem::directory_iterator(AWARE_SOURCE_DIR "/tests/fuzz/corpus/udp_frame")) {
    std::ifstream in(e.path(), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    CanFrame f;
    std::uint32_t peeked = 0;
    const auto* p = reinterpret_cast<const std::uint8_t*>(bytes.data());
    if (udp_decode_frame(p, bytes.size(), &f, nullptr) == Status::kOk && udp_peek_id(p, bytes.size(), &peeked)) {
      CHECK(peeked == f.id);
      ++checked;
    }
  }
  CHECK(checked > 0);
}

TEST_CASE("UDP wire format: truncated, corrupted and wrong-typed datagrams are refused", "[fault]") {
  std::uint8_t buf[kUdpMaxDatagram];
  std::size_t n = 0;
  REQUIRE(udp_encode_frame(fd_frame(0x321, 16), 1.0, buf, sizeof(buf), &n) == Status::kOk);
  CanFrame g;
  for (std::size_t k = 0; k < n; ++k) CHECK(udp_decode_frame(buf, k, &g, nullptr) != Status::kOk);  // every prefix
  // Random byte damage: refused or decoded into a valid frame, never out of bounds.
  std::mt19937 rng(3);
  int refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::uint8_t d[kUdpMaxDatagram];
    std::memcpy(d, buf, n);
    for (int k = 0; k < 1 + trial % 4; ++k) d[rng() % n] = static_cast<std::uint8_t>(rng());
    if (udp_decode_frame(d, n, &g, nullptr) != Status::kOk) {
      ++refused;
      continue;
    }
    CHECK(g.len <= (g.fd ? 64 : 8));
    CHECK((g.extended || g.id <= 0x7FF));
  }
  CHECK(refused > 1000);
  // dlc disagreeing with the data: python-can's dlc is the byte count.
  std::uint8_t d[kUdpMaxDatagram];
  std::memcpy(d, buf, n);
  for (std::size_t i = 0; i + 3 < n; ++i)
    if (std::memcmp(d + i, "\xA3" "dlc", 4) == 0) d[i + 4] = 12;  // fixint 16 -> 12
  CHECK(udp_decode_frame(d, n, &g, nullptr) == Status::kCorrupt);
  // Not a map at all.
  const std::uint8_t arr[] = {0x92, 0x01, 0x02};
  CHECK(udp_decode_frame(arr, sizeof(arr), &g, nullptr) == Status::kCorrupt);
  CHECK(udp_decode_frame(nullptr, 0, &g, nullptr) == Status::kCorrupt);
}

TEST_CASE("two UDP multicast buses exchange frames, with filters, skipping their own", "[unit]") {
  static CanBusStorage sa, sb;
  CanBus *a = nullptr, *b = nullptr;
  char why[256] = "";
  const char* spec = "udp:239.74.163.9:43199";  // not the default group: tests never meet a real bench
  REQUIRE(open_can_bus(spec, &sa, &a, why, sizeof(why)) == Status::kOk);
  REQUIRE(open_can_bus(spec, &sb, &b, why, sizeof(why)) == Status::kOk);
  const CanFrame f = fd_frame(0x42, 64);
  REQUIRE(a->send(f) == Status::kOk);
  CanFrame g;
  if (receive_within(b, &g, 1000) != Status::kOk) {
    aware::test::skip("no multicast loopback on this host (no route for 239.0.0.0/8?): the exchange is not checked");
  }
  CHECK(same(f, g));
  CHECK(g.rx_time.ns > 0);
  // a does not read its own frame back.
  CHECK(a->receive(&g) == Status::kEmpty);
  CHECK(a->stats().rx_own >= 1);
  // Filters: only 0x100-0x1FF pass at b.
  const CanFilter flt{0x100, 0x700};
  REQUIRE(b->set_filters(&flt, 1) == Status::kOk);
  REQUIRE(a->send(fd_frame(0x042, 8)) == Status::kOk);
  REQUIRE(a->send(fd_frame(0x142, 8)) == Status::kOk);
  REQUIRE(receive_within(b, &g, 1000) == Status::kOk);
  CHECK(g.id == 0x142);
  CHECK(b->stats().rx_filtered == 1);
  // A datagram that is not a frame is counted and survived.
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(43199);
  inet_pton(AF_INET, "239.74.163.9", &to.sin_addr);
  const char junk[] = "not msgpack at all";
  REQUIRE(::sendto(s, junk, sizeof(junk), 0, reinterpret_cast<const sockaddr*>(&to), sizeof(to)) > 0);
  ::close(s);
  REQUIRE(a->send(fd_frame(0x143, 8)) == Status::kOk);
  REQUIRE(receive_within(b, &g, 1000) == Status::kOk);
  CHECK(g.id == 0x143);
  CHECK(b->stats().rx_malformed == 1);
}

TEST_CASE("bad bus specs are refused with one line, and SocketCAN without AF_CAN fails clearly", "[fault]") {
  static CanBusStorage st;
  CanBus* bus = nullptr;
  char why[256] = "";
  CHECK(open_can_bus("serial:/dev/ttyS0", &st, &bus, why, sizeof(why)) == Status::kInvalidArgument);
  CHECK(std::string(why).find("unknown CAN bus") != std::string::npos);
  CHECK(open_can_bus("udp:10.0.0.1:43113", &st, &bus, why, sizeof(why)) == Status::kInvalidArgument);
  CHECK(open_can_bus("udp:239.1.1.1:99999", &st, &bus, why, sizeof(why)) == Status::kInvalidArgument);
  CHECK(bus == nullptr);
  if (!SocketCanBus::available()) {
    CHECK(open_can_bus("socketcan:vcan0", &st, &bus, why, sizeof(why)) == Status::kUnavailable);
    CHECK(std::string(why).find("AF_CAN") != std::string::npos);
    WARN("this kernel has no AF_CAN: SocketCAN I/O is not exercised here");
  } else {
    const Status s = open_can_bus("socketcan:aware_no_such_if", &st, &bus, why, sizeof(why));
    CHECK(s == Status::kInvalidArgument);
  }
}
