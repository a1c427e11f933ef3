// The CAN message set: the codec tables match models/can/aware.dbc signal by signal; values
// round-trip within half a step and saturate; LiDAR sectors survive dropped, reordered,
// duplicated, corrupted and wrong-length frames with every case counted.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "models/can/messages.hpp"

using namespace aware;
using namespace aware::models::can;

#ifndef AWARE_SOURCE_DIR
#define AWARE_SOURCE_DIR "."
#endif

TEST_CASE("the codec tables match the DBC file", "[unit]") {
  std::ifstream f(std::string(AWARE_SOURCE_DIR) + "/models/can/aware.dbc");
  REQUIRE(f.good());
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string dbc = ss.str();
  const std::regex bo(R"(BO_ (\d+) (\w+): (\d+) )");
  const std::regex sg(R"(^ SG_ (\w+) : (\d+)\|(\d+)@1([+-]) \(([-0-9.e]+),0\))");
  std::map<std::string, std::pair<int, int>> messages;  // name -> id, len
  std::map<std::string, std::vector<Signal>> signals;
  std::map<std::string, double> cycle;
  std::string current;
  std::istringstream lines(dbc);
  std::string line;
  std::map<int, std::string> by_id;
  while (std::getline(lines, line)) {
    std::smatch m;
    if (std::regex_search(line, m, bo) && line.rfind("BO_ ", 0) == 0) {
      current = m[2];
      messages[current] = {std::stoi(m[1]), std::stoi(m[3])};
      by_id[std::stoi(m[1])] = current;
    } else if (std::regex_search(line, m, sg)) {
      signals[current].push_back(Signal{nullptr, static_cast<std::uint16_t>(std::stoi(m[2])),
                                        static_cast<std::uint8_t>(std::stoi(m[3])), m[4] == "-", std::stod(m[5])});
    } else if (std::regex_search(line, m, std::regex(R"(BA_ "GenMsgCycleTime" BO_ (\d+) (\d+);)"))) {
      cycle[by_id[std::stoi(m[1])]] = std::stod(m[2]) / 1000.0;
    }
  }
  REQUIRE(messages.size() == kMessages.size());
  for (const MessageDef* d : kMessages) {
    INFO(d->name);
    REQUIRE(messages.count(d->name) == 1);
    CHECK(messages[d->name].first == d->id);
    CHECK(messages[d->name].second == d->len);
    CHECK(cycle[d->name] == Approx(d->period_s));
    const auto& s = signals[d->name];
    REQUIRE(static_cast<int>(s.size()) == d->n_signals);
    for (int i = 0; i < d->n_signals; ++i) {
      INFO(d->signals[i].name);
      CHECK(s[static_cast<std::size_t>(i)].start_bit == d->signals[i].start_bit);
      CHECK(s[static_cast<std::size_t>(i)].bits == d->signals[i].bits);
      CHECK(s[static_cast<std::size_t>(i)].is_signed == d->signals[i].is_signed);
      CHECK(s[static_cast<std::size_t>(i)].scale == Approx(d->signals[i].scale).epsilon(1e-9));
      CHECK(d->signals[i].start_bit + d->signals[i].bits <= 8 * d->len);  // inside the frame
    }
    // No two signals overlap.
    std::vector<int> owner(8 * d->len, -1);
    for (int i = 0; i < d->n_signals; ++i)
      for (int b = 0; b < d->signals[i].bits; ++b) {
        CHECK(owner[static_cast<std::size_t>(d->signals[i].start_bit + b)] == -1);
        owner[static_cast<std::size_t>(d->signals[i].start_bit + b)] = i;
      }
  }
}

TEST_CASE("messages round-trip within half a step, saturate, and refuse non-finite values", "[unit][fault]") {
  std::mt19937 rng(4);
  for (const MessageDef* d : kMessages) {
    std::vector<double> v(static_cast<std::size_t>(d->n_signals)), back(v.size());
    for (int trial = 0; trial < 200; ++trial) {
      for (int i = 0; i < d->n_signals; ++i) {
        const Signal& s = d->signals[i];
        const double hi = (s.is_signed ? std::ldexp(1.0, s.bits - 1) - 1 : std::ldexp(1.0, s.bits) - 1) * s.scale;
        const double lo = s.is_signed ? -std::ldexp(1.0, s.bits - 1) * s.scale : 0.0;
        v[static_cast<std::size_t>(i)] = std::uniform_real_distribution<double>(lo, hi)(rng);
      }
      std::uint8_t buf[64];
      REQUIRE(encode(*d, v.data(), buf));
      REQUIRE(decode(*d, buf, d->len, back.data()) == Status::kOk);
      for (int i = 0; i < d->n_signals; ++i)
        CHECK(std::abs(back[static_cast<std::size_t>(i)] - v[static_cast<std::size_t>(i)]) <= 0.5 * d->signals[i].scale + 1e-9);
    }
    std::uint8_t buf[64];
    CHECK(decode(*d, buf, d->len - 1u, back.data()) == Status::kCorrupt);  // wrong length
  }
  // Saturation instead of wrap-around: 40 m/s is beyond the 16-bit velocity.
  double sp[14] = {1, 2, 3, 40.0, -40.0, 0, 0, 0, 0, 0.5, 0, 1, 0, 7};
  std::uint8_t buf[64];
  REQUIRE(encode(kSetpoint, sp, buf));
  double out[14];
  REQUIRE(decode(kSetpoint, buf, 32, out) == Status::kOk);
  CHECK(out[3] == Approx(32.767));
  CHECK(out[4] == Approx(-32.768));
  CHECK(out[13] == 7);
  sp[9] = std::nan("");
  CHECK_FALSE(encode(kSetpoint, sp, buf));  // a NaN setpoint never reaches the wire
}

namespace {
std::vector<SectorPoint> sector_points(std::mt19937* rng, int n) {
  std::uniform_real_distribution<float> U(-1.0f, 1.0f);
  std::vector<SectorPoint> p(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const float az = 0.3f * U(*rng), el = 0.4f * U(*rng), r = 2.0f + 40.0f * (0.5f + 0.5f * U(*rng));
    p[static_cast<std::size_t>(i)] = {r * std::cos(el) * std::cos(az), r * std::cos(el) * std::sin(az), r * std::sin(el),
                                      5e-3f * static_cast<float>(i) / static_cast<float>(n)};
  }
  return p;
}
}  // namespace

TEST_CASE("a LiDAR sector round-trips through frames within the stated precision", "[unit]") {
  std::mt19937 rng(1);
  auto pts = sector_points(&rng, kMaxSectorPoints);
  SectorHeader h;
  h.scan_seq = 77;
  h.sector = 3;
  h.scan_start_us = 123456789012ull;
  h.sector_offset_us = 3000;
  std::array<std::array<std::uint8_t, 64>, kMaxTransferFrames> frames{};
  int skipped = 0;
  const int nf = encode_sector(h, pts.data(), static_cast<int>(pts.size()), 9, frames.data(), kMaxTransferFrames, &skipped);
  REQUIRE(nf == frames_for(kMaxSectorPoints));
  CHECK(skipped == 0);
  static SectorReassembler<4> rx;
  SectorHeader got;
  std::vector<SectorPoint> out(kMaxSectorPoints);
  Status st = Status::kEmpty;
  for (int f = 0; f < nf; ++f) st = rx.push(frames[static_cast<std::size_t>(f)].data(), 64, &got, out.data());
  REQUIRE(st == Status::kOk);
  CHECK(got.scan_seq == 77);
  CHECK(got.sector == 3);
  CHECK(got.scan_start_us == 123456789012ull);
  REQUIRE(got.n_points == kMaxSectorPoints);
  double worst = 0.0, worst_t = 0.0;
  for (int i = 0; i < kMaxSectorPoints; ++i) {
    const auto& a = pts[static_cast<std::size_t>(i)];
    const auto& b = out[static_cast<std::size_t>(i)];
    const double r = std::hypot(a.x, a.y, a.z);
    // Half a step: 5 mm in range, and the 0.6 x 0.8 rad box over 1023 steps, 0.4 mrad per axis.
    const double bound = 0.005 + r * 0.0004 * std::sqrt(2.0) + 1e-4;
    worst = std::max(worst, static_cast<double>(std::hypot(a.x - b.x, a.y - b.y, a.z - b.z)) / bound);
    worst_t = std::max(worst_t, static_cast<double>(std::abs(a.t_s - b.t_s)));
  }
  INFO("worst error / bound " << worst);
  CHECK(worst <= 1.0);
  CHECK(got.dt_unit_us == 80);  // 5 ms / 63, rounded up
  CHECK(worst_t <= 40.1e-6);
  // Bad points are skipped and counted, not sent.
  pts[5].x = std::nanf("");
  pts[6] = {0.001f, 0, 0, 0};  // closer than 1 cm
  encode_sector(h, pts.data(), static_cast<int>(pts.size()), 10, frames.data(), kMaxTransferFrames, &skipped);
  CHECK(skipped == 2);
}

TEST_CASE("dropped, reordered, duplicated, corrupted and wrong-length LiDAR frames are counted and survived",
          "[fault]") {
  std::mt19937 rng(2);
  static SectorReassembler<4> rx;
  SectorHeader got;
  std::vector<SectorPoint> out(kMaxSectorPoints);
  int completed = 0, expected_complete = 0;
  for (int t = 0; t < 200; ++t) {
    auto pts = sector_points(&rng, 50 + static_cast<int>(rng() % 500));
    std::array<std::array<std::uint8_t, 64>, kMaxTransferFrames> frames{};
    const int nf = encode_sector(SectorHeader{}, pts.data(), static_cast<int>(pts.size()), static_cast<std::uint8_t>(t),
                                 frames.data(), kMaxTransferFrames, nullptr);
    std::vector<int> order(static_cast<std::size_t>(nf));
    for (int i = 0; i < nf; ++i) order[static_cast<std::size_t>(i)] = i;
    const int kind = t % 5;
    if (kind == 1) std::shuffle(order.begin(), order.end(), rng);       // reordered: still completes
    if (kind == 2) {  // duplicated, inside the transfer and after it: still completes once
      order.insert(order.begin() + static_cast<long>(rng() % order.size()), order[rng() % order.size()]);
      order.push_back(order[rng() % order.size()]);
    }
    if (kind == 3) order.erase(order.begin() + static_cast<long>(rng() % order.size()));  // dropped
    if (kind == 4) frames[rng() % static_cast<unsigned>(nf)][2 + rng() % 62] ^= 0x40;     // corrupted
    if (kind <= 2) ++expected_complete;
    for (int i : order) {
      if (rx.push(frames[static_cast<std::size_t>(i)].data(), 64, &got, out.data()) == Status::kOk) {
        ++completed;
        REQUIRE(got.n_points == pts.size());
      }
    }
    std::uint8_t short_frame[20] = {};
    CHECK(rx.push(short_frame, sizeof(short_frame), &got, out.data()) == Status::kCorrupt);  // wrong length
  }
  CHECK(completed == expected_complete);
  CHECK(rx.stats().duplicates == 80);
  CHECK(rx.stats().bad_length == 200);
  CHECK(rx.stats().crc_failures >= 35);  // a flipped header field may fail the header check instead
  CHECK(rx.stats().abandoned >= 30);     // the dropped ones, pushed out by newer transfers
  // Random garbage frames never complete a sector and never crash.
  for (int i = 0; i < 5000; ++i) {
    std::uint8_t g[64];
    for (auto& b : g) b = static_cast<std::uint8_t>(rng());
    CHECK(rx.push(g, 64, &got, out.data()) != Status::kOk);
  }
}
