// The CAN message set of models/can/aware.dbc as tables, and a codec driven by them: every
// signal little-endian (Intel bit order) at its start bit, scaled, saturated to its range. The
// tests parse the DBC file and check it against these tables, so the two cannot drift apart.
//
// Bytes in, bytes out (no hal types): boards put them into CAN frames.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "core/crc.hpp"
#include "core/status.hpp"

namespace aware::models::can {

struct Signal {
  const char* name;
  std::uint16_t start_bit;
  std::uint8_t bits;
  bool is_signed;
  double scale;
};

struct MessageDef {
  const char* name;
  std::uint16_t id;
  std::uint8_t len;  // payload bytes (a valid CAN FD length)
  const Signal* signals;
  int n_signals;
  double period_s;   // the default schedule (GenMsgCycleTime); 0: event-driven
};

// Node ids (HEARTBEAT.node_id).
inline constexpr std::uint8_t kNodeFlightComputer = 1;
inline constexpr std::uint8_t kNodeHil = 2;

inline constexpr Signal kHeartbeatSignals[] = {
    {"node_id", 0, 8, false, 1}, {"state", 8, 8, false, 1}, {"seq", 16, 8, false, 1}, {"uptime_ms", 32, 32, false, 1}};
inline constexpr Signal kSetpointSignals[] = {
    {"pos_x", 0, 32, true, 0.001},    {"pos_y", 32, 32, true, 0.001},   {"pos_z", 64, 32, true, 0.001},
    {"vel_x", 96, 16, true, 0.001},   {"vel_y", 112, 16, true, 0.001},  {"vel_z", 128, 16, true, 0.001},
    {"acc_x", 144, 16, true, 0.001},  {"acc_y", 160, 16, true, 0.001},  {"acc_z", 176, 16, true, 0.001},
    {"yaw", 192, 16, true, 0.0001},   {"yaw_rate", 208, 16, true, 0.001}, {"valid", 224, 1, false, 1},
    {"hold", 225, 1, false, 1},       {"seq", 232, 8, false, 1}};
inline constexpr Signal kImuSignals[] = {
    {"stamp_us", 0, 48, false, 1},   {"gyro_x", 48, 16, true, 0.001},  {"gyro_y", 64, 16, true, 0.001},
    {"gyro_z", 80, 16, true, 0.001}, {"accel_x", 96, 16, true, 0.002}, {"accel_y", 112, 16, true, 0.002},
    {"accel_z", 128, 16, true, 0.002}, {"seq", 144, 8, false, 1}};
inline constexpr Signal kPilotSignals[] = {{"vel_x", 0, 16, true, 0.001},     {"vel_y", 16, 16, true, 0.001},
                                           {"vel_z", 32, 16, true, 0.001},    {"yaw_rate", 48, 16, true, 0.001},
                                           {"mode", 64, 8, false, 1},         {"seq", 72, 8, false, 1}};
inline constexpr Signal kStatusSignals[] = {{"exec_mode", 0, 8, false, 1},       {"safe_action", 8, 8, false, 1},
                                            {"lio_phase", 16, 8, false, 1},       {"flags", 24, 8, false, 1},
                                            {"deadline_misses", 32, 32, false, 1}, {"frames", 64, 32, false, 1},
                                            {"inputs_rejected", 96, 32, false, 1}, {"hold_reason", 128, 8, false, 1},
                                            {"lio_resets", 136, 8, false, 1}};
inline constexpr double kQuatScale = 1.0 / 32767.0;
inline constexpr Signal kEstimateSignals[] = {
    {"stamp_us", 0, 48, false, 1},        {"pos_x", 48, 32, true, 0.001},       {"pos_y", 80, 32, true, 0.001},
    {"pos_z", 112, 32, true, 0.001},      {"quat_x", 144, 16, true, kQuatScale}, {"quat_y", 160, 16, true, kQuatScale},
    {"quat_z", 176, 16, true, kQuatScale}, {"quat_w", 192, 16, true, kQuatScale}, {"seq", 208, 8, false, 1}};
// ODOMETRY: the odometry at IMU rate (in the spirit of MAVLink ODOMETRY; diagonal sigmas only, to
// fit one 64-byte FD frame). Sigmas saturate at 6.5535 (m, rad, m/s).
inline constexpr Signal kOdometrySignals[] = {
    {"stamp_us", 0, 48, false, 1},         {"pos_x", 48, 32, true, 0.001},          {"pos_y", 80, 32, true, 0.001},
    {"pos_z", 112, 32, true, 0.001},       {"quat_x", 144, 16, true, kQuatScale},   {"quat_y", 160, 16, true, kQuatScale},
    {"quat_z", 176, 16, true, kQuatScale}, {"quat_w", 192, 16, true, kQuatScale},   {"vel_x", 208, 16, true, 0.001},
    {"vel_y", 224, 16, true, 0.001},       {"vel_z", 240, 16, true, 0.001},         {"rate_x", 256, 16, true, 0.001},
    {"rate_y", 272, 16, true, 0.001},      {"rate_z", 288, 16, true, 0.001},        {"pos_sigma_x", 304, 16, false, 1e-4},
    {"pos_sigma_y", 320, 16, false, 1e-4}, {"pos_sigma_z", 336, 16, false, 1e-4},   {"rot_sigma_x", 352, 16, false, 1e-4},
    {"rot_sigma_y", 368, 16, false, 1e-4}, {"rot_sigma_z", 384, 16, false, 1e-4},   {"vel_sigma_x", 400, 16, false, 1e-4},
    {"vel_sigma_y", 416, 16, false, 1e-4}, {"vel_sigma_z", 432, 16, false, 1e-4},   {"latency_us", 448, 16, false, 1},
    {"quality", 464, 8, false, 1},         {"reset_counter", 472, 8, false, 1},     {"seq", 480, 8, false, 1}};
inline constexpr Signal kTimingSignals[] = {{"frame_us", 0, 32, false, 1},  {"decision_us", 32, 32, false, 1},
                                            {"lio_us", 64, 32, false, 1},   {"overruns", 96, 16, false, 1},
                                            {"seq", 112, 16, false, 1}};
inline constexpr Signal kLidarSignals[] = {{"transfer_id", 0, 8, false, 1}, {"frame_index", 8, 8, false, 1}};

template <std::size_t N>
constexpr int count(const Signal (&)[N]) {
  return static_cast<int>(N);
}

inline constexpr MessageDef kHeartbeat{"HEARTBEAT", 0x010, 8, kHeartbeatSignals, count(kHeartbeatSignals), 0.1};
inline constexpr MessageDef kSetpoint{"SETPOINT", 0x020, 32, kSetpointSignals, count(kSetpointSignals), 0.005};
inline constexpr MessageDef kImu{"IMU", 0x030, 20, kImuSignals, count(kImuSignals), 0.005};
inline constexpr MessageDef kPilot{"PILOT", 0x040, 12, kPilotSignals, count(kPilotSignals), 0.02};
inline constexpr MessageDef kStatus{"STATUS", 0x050, 20, kStatusSignals, count(kStatusSignals), 0.1};
inline constexpr MessageDef kEstimate{"ESTIMATE", 0x058, 32, kEstimateSignals, count(kEstimateSignals), 0.1};
inline constexpr MessageDef kOdometry{"ODOMETRY", 0x028, 64, kOdometrySignals, count(kOdometrySignals), 0.005};
inline constexpr MessageDef kTiming{"TIMING", 0x060, 16, kTimingSignals, count(kTimingSignals), 0.1};
inline constexpr MessageDef kLidarBlock{"LIDAR_BLOCK", 0x100, 64, kLidarSignals, count(kLidarSignals), 0.0};
inline constexpr std::array<const MessageDef*, 9> kMessages{&kHeartbeat, &kSetpoint, &kOdometry, &kImu,       &kPilot,
                                                            &kStatus,    &kEstimate, &kTiming,   &kLidarBlock};

// Raw signal access (Intel / little-endian bit numbering as in the DBC).
inline void put_raw(std::uint8_t* d, const Signal& s, std::uint64_t raw) {
  for (int b = 0; b < s.bits; ++b) {
    const int bit = s.start_bit + b;
    const auto mask = static_cast<std::uint8_t>(1u << (bit % 8));
    if ((raw >> b) & 1u) {
      d[bit / 8] = static_cast<std::uint8_t>(d[bit / 8] | mask);
    } else {
      d[bit / 8] = static_cast<std::uint8_t>(d[bit / 8] & ~mask);
    }
  }
}
inline std::uint64_t get_raw(const std::uint8_t* d, const Signal& s) {
  std::uint64_t v = 0;
  for (int b = 0; b < s.bits; ++b) {
    const int bit = s.start_bit + b;
    v |= static_cast<std::uint64_t>((d[bit / 8] >> (bit % 8)) & 1u) << b;
  }
  return v;
}

// Physical value in, saturated to the signal's range; false for NaN/Inf (the caller refuses the
// whole message: a non-finite setpoint never reaches the wire).
inline bool put(std::uint8_t* d, const Signal& s, double value) {
  if (!std::isfinite(value)) return false;
  const double q = std::round(value / s.scale);
  const double hi = s.is_signed ? std::ldexp(1.0, s.bits - 1) - 1 : std::ldexp(1.0, s.bits) - 1;
  const double lo = s.is_signed ? -std::ldexp(1.0, s.bits - 1) : 0.0;
  const auto i = static_cast<std::int64_t>(q < lo ? lo : (q > hi ? hi : q));
  const std::uint64_t mask = s.bits == 64 ? ~0ull : ((1ull << s.bits) - 1);
  put_raw(d, s, static_cast<std::uint64_t>(i) & mask);
  return true;
}
inline double get(const std::uint8_t* d, const Signal& s) {
  std::uint64_t raw = get_raw(d, s);
  if (s.is_signed && s.bits < 64 && ((raw >> (s.bits - 1)) & 1u)) raw |= ~0ull << s.bits;  // sign-extend
  const double v = s.is_signed ? static_cast<double>(static_cast<std::int64_t>(raw)) : static_cast<double>(raw);
  return v * s.scale;
}

// Encodes `values` (one per signal, in table order) into d[0..m.len); false if any is non-finite.
inline bool encode(const MessageDef& m, const double* values, std::uint8_t* d) {
  std::memset(d, 0, m.len);
  for (int i = 0; i < m.n_signals; ++i)
    if (!put(d, m.signals[i], values[i])) return false;
  return true;
}
// kCorrupt for a wrong length (the frame is not this message).
inline Status decode(const MessageDef& m, const std::uint8_t* d, std::size_t len, double* values) {
  if (len != m.len) return Status::kCorrupt;
  for (int i = 0; i < m.n_signals; ++i) values[i] = get(d, m.signals[i]);
  return Status::kOk;
}

// --- LiDAR sectors as multi-frame transfers -----------------------------------------------
//
// Frame: [transfer_id u8][frame_index u8][62 payload bytes]. Transfer payload: SectorHeader (28
// bytes, little-endian), then n_points x 5-byte points, then CRC-16/CCITT-FALSE (2 bytes, over
// every payload byte before it). Unused bytes of the last frame are zero.
//
// A point (40 bits, little-endian): dt (6 bits, in the header's dt_unit_us after the sector start), range (14
// bits, 1 cm, 0.01 to 163.83 m), azimuth and elevation (10 bits each, the sector's own
// [min, max] box from the header in 1024 steps). Direction is azimuth = atan2(y, x), elevation =
// atan2(z, hypot(x, y)) in the body frame.
//
// Why 5 bytes and not 3: 1 cm in range over 0-160 m alone needs 14 bits, and a direction good to
// about 0.05 deg another 20; 3 bytes would need the sensor's scan pattern on both ends.

inline constexpr int kLidarFramePayload = 62;
inline constexpr int kSectorHeaderBytes = 28;
inline constexpr int kPointBytes = 5;
inline constexpr int kPointDtMax = 63;             // dt steps; a sector spans at most 63 x 255 us = 16 ms
inline constexpr double kPointRangeUnitM = 0.01;
inline constexpr int kPointRangeMax = (1 << 14) - 1;
inline constexpr int kAngleSteps = 1023;
inline constexpr int kMaxSectorPoints = 600;       // 3028 payload bytes, 49 frames
inline constexpr int kMaxTransferFrames =
    (kSectorHeaderBytes + kMaxSectorPoints * kPointBytes + 2 + kLidarFramePayload - 1) / kLidarFramePayload;

struct SectorHeader {
  std::uint16_t scan_seq = 0;        // one per LiDAR scan
  std::uint8_t sector = 0;           // index in the scan
  std::uint8_t flags = 0;            // bit0: the last sector of the scan
  std::uint16_t n_points = 0;
  std::uint8_t n_frames = 0;         // frames in this transfer
  std::uint8_t dt_unit_us = 1;       // point time step: the sector's span / 63, rounded up
  std::uint64_t scan_start_us = 0;   // 48 bits on the wire
  std::uint32_t sector_offset_us = 0;  // sector start after the scan start
  std::uint16_t scan_duration_10us = 0;  // the whole scan (10 us units)
  std::int16_t az_min_cdeg = 0, az_max_cdeg = 0, el_min_cdeg = 0, el_max_cdeg = 0;  // 0.01 deg
};

struct SectorPoint {
  float x = 0, y = 0, z = 0;   // body frame, m
  float t_s = 0;               // after the sector start
};

inline void put_le(std::uint8_t* d, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) d[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline std::uint64_t get_le(const std::uint8_t* d, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint64_t>(d[i]) << (8 * i);
  return v;
}

inline void write_header(const SectorHeader& h, std::uint8_t* d) {
  put_le(d + 0, h.scan_seq, 2);
  d[2] = h.sector;
  d[3] = h.flags;
  put_le(d + 4, h.n_points, 2);
  d[6] = h.n_frames;
  d[7] = h.dt_unit_us;
  put_le(d + 8, h.scan_start_us, 6);
  put_le(d + 14, h.sector_offset_us, 4);
  put_le(d + 18, h.scan_duration_10us, 2);
  put_le(d + 20, static_cast<std::uint16_t>(h.az_min_cdeg), 2);
  put_le(d + 22, static_cast<std::uint16_t>(h.az_max_cdeg), 2);
  put_le(d + 24, static_cast<std::uint16_t>(h.el_min_cdeg), 2);
  put_le(d + 26, static_cast<std::uint16_t>(h.el_max_cdeg), 2);
}
inline SectorHeader read_header(const std::uint8_t* d) {
  SectorHeader h;
  h.scan_seq = static_cast<std::uint16_t>(get_le(d + 0, 2));
  h.sector = d[2];
  h.flags = d[3];
  h.n_points = static_cast<std::uint16_t>(get_le(d + 4, 2));
  h.n_frames = d[6];
  h.dt_unit_us = d[7];
  h.scan_start_us = get_le(d + 8, 6);
  h.sector_offset_us = static_cast<std::uint32_t>(get_le(d + 14, 4));
  h.scan_duration_10us = static_cast<std::uint16_t>(get_le(d + 18, 2));
  h.az_min_cdeg = static_cast<std::int16_t>(get_le(d + 20, 2));
  h.az_max_cdeg = static_cast<std::int16_t>(get_le(d + 22, 2));
  h.el_min_cdeg = static_cast<std::int16_t>(get_le(d + 24, 2));
  h.el_max_cdeg = static_cast<std::int16_t>(get_le(d + 26, 2));
  return h;
}

inline constexpr int payload_bytes(int n_points) { return kSectorHeaderBytes + n_points * kPointBytes + 2; }
inline constexpr int frames_for(int n_points) {
  return (payload_bytes(n_points) + kLidarFramePayload - 1) / kLidarFramePayload;
}

// Builds the frames of one sector (point times t_s after the sector start, within 16 ms). Fills
// the header's n_points, n_frames, dt_unit_us and angle box. Points beyond kMaxSectorPoints, with a non-finite
// coordinate, or out of range are skipped and counted in *skipped. Returns the frame count.
inline int encode_sector(SectorHeader h, const SectorPoint* pts, int n, std::uint8_t transfer_id,
                         std::array<std::uint8_t, 64>* frames, int max_frames, int* skipped) {
  constexpr double kDeg = 57.29577951308232;
  int bad = 0;
  // The sector's angle box (0.01 deg, widened by one unit so that rounding stays inside).
  double az_lo = 1e9, az_hi = -1e9, el_lo = 1e9, el_hi = -1e9;
  int used = 0;
  const auto usable = [&](const SectorPoint& p) {
    const double r = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    return std::isfinite(r) && std::isfinite(p.t_s) && r >= kPointRangeUnitM &&
           r <= kPointRangeMax * kPointRangeUnitM && p.t_s >= 0.0f && p.t_s <= kPointDtMax * 255e-6;
  };
  double t_max = 0.0;
  for (int i = 0; i < n; ++i)
    if (usable(pts[i])) t_max = std::fmax(t_max, pts[i].t_s);
  h.dt_unit_us = static_cast<std::uint8_t>(std::clamp(std::ceil(t_max * 1e6 / kPointDtMax), 1.0, 255.0));
  const double dt_unit_s = h.dt_unit_us * 1e-6;
  for (int i = 0; i < n; ++i) {
    if (!usable(pts[i]) || used >= kMaxSectorPoints) continue;
    ++used;
    const double az = std::atan2(pts[i].y, pts[i].x) * kDeg;
    const double el = std::atan2(pts[i].z, std::hypot(pts[i].x, pts[i].y)) * kDeg;
    az_lo = std::fmin(az_lo, az);
    az_hi = std::fmax(az_hi, az);
    el_lo = std::fmin(el_lo, el);
    el_hi = std::fmax(el_hi, el);
  }
  if (used == 0) az_lo = az_hi = el_lo = el_hi = 0.0;
  h.az_min_cdeg = static_cast<std::int16_t>(std::floor(az_lo * 100.0));
  h.az_max_cdeg = static_cast<std::int16_t>(std::ceil(az_hi * 100.0) + 1);
  h.el_min_cdeg = static_cast<std::int16_t>(std::floor(el_lo * 100.0));
  h.el_max_cdeg = static_cast<std::int16_t>(std::ceil(el_hi * 100.0) + 1);
  h.n_points = static_cast<std::uint16_t>(used);
  h.n_frames = static_cast<std::uint8_t>(frames_for(used));
  if (h.n_frames > max_frames) return 0;
  std::uint8_t payload[kMaxTransferFrames * kLidarFramePayload] = {};
  write_header(h, payload);
  const double az0 = h.az_min_cdeg / 100.0, el0 = h.el_min_cdeg / 100.0;
  const double az_step = (h.az_max_cdeg - h.az_min_cdeg) / 100.0 / kAngleSteps;
  const double el_step = (h.el_max_cdeg - h.el_min_cdeg) / 100.0 / kAngleSteps;
  int k = 0;
  for (int i = 0; i < n; ++i) {
    if (!usable(pts[i]) || k >= used) {
      ++bad;
      continue;
    }
    const SectorPoint& p = pts[i];
    const double r = std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
    const double az = std::atan2(p.y, p.x) * kDeg, el = std::atan2(p.z, std::hypot(p.x, p.y)) * kDeg;
    const auto clampi = [](double v, int hi) { return static_cast<std::uint64_t>(v < 0 ? 0 : (v > hi ? hi : v)); };
    const std::uint64_t dt = clampi(std::round(p.t_s / dt_unit_s), kPointDtMax);
    const std::uint64_t rr = clampi(std::round(r / kPointRangeUnitM), kPointRangeMax);
    const std::uint64_t qa = clampi(std::round((az - az0) / az_step), kAngleSteps);
    const std::uint64_t qe = clampi(std::round((el - el0) / el_step), kAngleSteps);
    put_le(payload + kSectorHeaderBytes + k * kPointBytes, dt | (rr << 6) | (qa << 20) | (qe << 30), kPointBytes);
    ++k;
  }
  const int body = kSectorHeaderBytes + used * kPointBytes;
  put_le(payload + body, crc16_ccitt_false(payload, static_cast<std::size_t>(body)), 2);
  for (int f = 0; f < h.n_frames; ++f) {
    frames[f].fill(0);
    frames[f][0] = transfer_id;
    frames[f][1] = static_cast<std::uint8_t>(f);
    std::memcpy(frames[f].data() + 2, payload + f * kLidarFramePayload, kLidarFramePayload);
  }
  if (skipped != nullptr) *skipped = bad;
  return h.n_frames;
}

// Decodes the points of a complete, checked payload.
inline void decode_points(const SectorHeader& h, const std::uint8_t* payload, SectorPoint* out) {
  constexpr double kRad = 0.017453292519943295;
  const double az0 = h.az_min_cdeg / 100.0, el0 = h.el_min_cdeg / 100.0;
  const double az_step = (h.az_max_cdeg - h.az_min_cdeg) / 100.0 / kAngleSteps;
  const double el_step = (h.el_max_cdeg - h.el_min_cdeg) / 100.0 / kAngleSteps;
  for (int k = 0; k < h.n_points; ++k) {
    const std::uint64_t v = get_le(payload + kSectorHeaderBytes + k * kPointBytes, kPointBytes);
    const double t = static_cast<double>(v & 0x3F) * h.dt_unit_us * 1e-6;
    const double r = static_cast<double>((v >> 6) & 0x3FFF) * kPointRangeUnitM;
    const double az = (az0 + static_cast<double>((v >> 20) & 0x3FF) * az_step) * kRad;
    const double el = (el0 + static_cast<double>((v >> 30) & 0x3FF) * el_step) * kRad;
    out[k].x = static_cast<float>(r * std::cos(el) * std::cos(az));
    out[k].y = static_cast<float>(r * std::cos(el) * std::sin(az));
    out[k].z = static_cast<float>(r * std::sin(el));
    out[k].t_s = static_cast<float>(t);
  }
}

struct ReassemblyStats {
  std::uint64_t frames = 0, completed = 0;
  std::uint64_t duplicates = 0;      // a frame index seen twice in one transfer (ignored)
  std::uint64_t bad_length = 0;      // not a 64-byte frame
  std::uint64_t bad_index = 0;       // frame index beyond the transfer's frame count
  std::uint64_t crc_failures = 0;    // complete but the CRC (or the header) does not check
  std::uint64_t abandoned = 0;       // incomplete transfers pushed out by newer ones
};

// Reassembles sectors from frames that may arrive reordered, duplicated, corrupted or not at
// all. Fixed memory: `Slots` transfers in flight.
template <int Slots>
class SectorReassembler {
 public:
  // kOk: a sector completed (header and points written, n_points of them); kEmpty: frame stored,
  // nothing complete yet; kCorrupt / kInvalidArgument: frame refused (counted).
  Status push(const std::uint8_t* data, std::size_t len, SectorHeader* h, SectorPoint* pts) {
    ++stats_.frames;
    if (len != 64) {
      ++stats_.bad_length;
      return Status::kCorrupt;
    }
    const std::uint8_t tid = data[0], idx = data[1];
    if (idx >= kMaxTransferFrames) {
      ++stats_.bad_index;
      return Status::kInvalidArgument;
    }
    Slot* s = find_or_claim(tid);
    if (s->done || (s->have & (1ull << idx))) {
      ++stats_.duplicates;
      return Status::kEmpty;
    }
    std::memcpy(s->payload + idx * kLidarFramePayload, data + 2, kLidarFramePayload);
    s->have |= 1ull << idx;
    if (idx == 0) {
      s->n_frames = s->payload[6];
      const int n_points = static_cast<int>(get_le(s->payload + 4, 2));
      if (s->n_frames == 0 || s->n_frames > kMaxTransferFrames || n_points > kMaxSectorPoints ||
          s->n_frames != frames_for(n_points)) {
        ++stats_.crc_failures;  // a header that cannot be right: the transfer is dropped
        s->used = false;
        return Status::kCorrupt;
      }
    }
    if (s->n_frames == 0) return Status::kEmpty;  // frame 0 not here yet
    if ((s->have >> s->n_frames) != 0) {
      ++stats_.bad_index;
      s->used = false;
      return Status::kInvalidArgument;
    }
    if (s->have != (s->n_frames >= 64 ? ~0ull : ((1ull << s->n_frames) - 1))) return Status::kEmpty;
    s->done = true;  // kept until reused, so late duplicates are recognised
    const SectorHeader hh = read_header(s->payload);
    const int body = kSectorHeaderBytes + hh.n_points * kPointBytes;
    if (crc16_ccitt_false(s->payload, static_cast<std::size_t>(body)) !=
        static_cast<std::uint16_t>(get_le(s->payload + body, 2))) {
      ++stats_.crc_failures;
      return Status::kCorrupt;
    }
    *h = hh;
    decode_points(hh, s->payload, pts);
    ++stats_.completed;
    return Status::kOk;
  }
  const ReassemblyStats& stats() const { return stats_; }

 private:
  struct Slot {
    bool used = false;
    bool done = false;
    std::uint8_t tid = 0;
    std::uint8_t n_frames = 0;
    std::uint64_t have = 0;  // bit per frame index
    std::uint64_t order = 0;
    std::uint8_t payload[kMaxTransferFrames * kLidarFramePayload]{};
  };
  Slot* find_or_claim(std::uint8_t tid) {
    for (auto& s : slots_) {
      if (s.used && s.tid == tid) return &s;
    }
    // A free slot, else the oldest one: transfers arrive roughly in order, so an unfinished
    // transfer that Slots newer ones have overtaken has lost frames (abandoned, counted).
    Slot* pick = nullptr;
    for (auto& s : slots_)
      if (!s.used) {
        pick = &s;
        break;
      }
    if (pick == nullptr)
      for (auto& s : slots_)
        if (pick == nullptr || s.order < pick->order) pick = &s;
    Slot* oldest = pick;
    if (oldest->used && !oldest->done) ++stats_.abandoned;
    oldest->used = true;
    oldest->done = false;
    oldest->tid = tid;
    oldest->n_frames = 0;
    oldest->have = 0;
    oldest->order = ++clock_;
    return oldest;
  }
  std::array<Slot, Slots> slots_{};
  std::uint64_t clock_ = 0;
  ReassemblyStats stats_{};
};
static_assert(kMaxTransferFrames <= 64, "the reassembler keeps one bit per frame in a 64-bit mask");

}  // namespace aware::models::can
