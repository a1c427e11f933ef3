// Bus time of CAN and CAN FD frames (ISO 11898-1:2015 frame layout, worst-case bit stuffing) and
// the load of a message schedule at given arbitration and data bit rates.
#pragma once

#include <cstdint>

namespace aware::models::can {

struct FrameTime {
  double nominal_bits = 0;  // at the arbitration bit rate
  double data_bits = 0;     // at the data bit rate (CAN FD with BRS), else 0
  double seconds(double nominal_bps, double data_bps) const { return nominal_bits / nominal_bps + data_bits / data_bps; }
};

// Worst case: dynamic stuff bits after every four equal bits from SOF to the end of the data
// (one per four bits), fixed stuff bits in the FD CRC field, then delimiters, ACK, EOF and IFS.
constexpr FrameTime frame_time(int len, bool fd, bool brs, bool extended) {
  FrameTime t;
  if (!fd) {
    const int head = extended ? 39 : 19;  // SOF, id, RTR/SRR/IDE, r0, DLC
    const int stuffed = head + 8 * len + 15;  // + CRC-15
    t.nominal_bits = stuffed + (stuffed - 1) / 4 + 1 + 2 + 7 + 3;  // CRC delim, ACK, EOF, IFS
    return t;
  }
  const int arb = extended ? 33 : 14;  // SOF, id (+SRR, IDE, ext id), RRS, IDE, FDF, res, BRS
  const int crc = len <= 16 ? 17 : 21;
  const int data_dyn = 1 + 4 + 8 * len;  // ESI, DLC, data
  const int dyn_stuff = (arb + data_dyn - 1) / 4;
  const int fixed_stuff = crc == 17 ? 6 : 7;  // stuff count (4) and CRC with one fixed stuff bit per 4
  const double data_phase = data_dyn + 4 + crc + fixed_stuff + dyn_stuff * double(data_dyn) / (arb + data_dyn);
  const double arb_phase = arb + dyn_stuff * double(arb) / (arb + data_dyn);
  const double tail = 1 + 2 + 7 + 3;  // CRC delimiter, ACK slot + delimiter, EOF, IFS (nominal rate)
  if (brs) {
    t.nominal_bits = arb_phase + tail;
    t.data_bits = data_phase;
  } else {
    t.nominal_bits = arb_phase + data_phase + tail;
  }
  return t;
}

}  // namespace aware::models::can
