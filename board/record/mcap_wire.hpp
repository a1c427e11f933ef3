// MCAP's serialization (little-endian integers, uint32-prefixed strings and maps) and its opcodes,
// shared by the writer and the reader. The Cursor never reads past its end: every take reports
// whether the bytes were there.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>

#include "board/record/mcap.hpp"

namespace aware::mcap::wire {

inline constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};
inline constexpr std::uint8_t kOpHeader = 0x01, kOpFooter = 0x02, kOpSchema = 0x03, kOpChannel = 0x04,
                              kOpMessage = 0x05, kOpChunk = 0x06, kOpMessageIndex = 0x07, kOpChunkIndex = 0x08,
                              kOpAttachment = 0x09, kOpAttachmentIndex = 0x0A, kOpStatistics = 0x0B,
                              kOpMetadata = 0x0C, kOpMetadataIndex = 0x0D, kOpSummaryOffset = 0x0E,
                              kOpDataEnd = 0x0F;

inline void put_u8(std::string* s, std::uint8_t v) { s->push_back(static_cast<char>(v)); }
inline void put_le(std::string* s, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) s->push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}
inline void put_u16(std::string* s, std::uint16_t v) { put_le(s, v, 2); }
inline void put_u32(std::string* s, std::uint32_t v) { put_le(s, v, 4); }
inline void put_u64(std::string* s, std::uint64_t v) { put_le(s, v, 8); }
inline void put_string(std::string* s, const std::string& v) {
  put_u32(s, static_cast<std::uint32_t>(v.size()));
  *s += v;
}
inline void put_map(std::string* s, const KeyValues& kv) {
  std::string b;
  for (const auto& [k, v] : kv) {
    put_string(&b, k);
    put_string(&b, v);
  }
  put_string(s, b);
}
inline std::string record(std::uint8_t op, const std::string& body) {
  std::string r;
  r.reserve(9 + body.size());
  put_u8(&r, op);
  put_u64(&r, body.size());
  r += body;
  return r;
}
inline std::string schema_body(const Schema& s) {
  std::string b;
  put_u16(&b, s.id);
  put_string(&b, s.name);
  put_string(&b, s.encoding);
  put_string(&b, s.data);
  return b;
}
inline std::string channel_body(const Channel& c) {
  std::string b;
  put_u16(&b, c.id);
  put_u16(&b, c.schema_id);
  put_string(&b, c.topic);
  put_string(&b, c.message_encoding);
  put_map(&b, c.metadata);
  return b;
}

struct Cursor {
  const std::uint8_t* p;
  std::size_t n;
  bool ok = true;

  std::size_t left() const { return n; }
  bool take(void* out, std::size_t k) {
    if (!ok || k > n) return ok = false;
    if (out != nullptr) std::memcpy(out, p, k);
    p += k;
    n -= k;
    return true;
  }
  std::uint64_t le(int bytes) {
    std::uint8_t b[8] = {};
    if (!take(b, static_cast<std::size_t>(bytes))) return 0;
    std::uint64_t v = 0;
    for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | b[i];
    return v;
  }
  std::uint8_t u8() { return static_cast<std::uint8_t>(le(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  // A string or byte field of `len` bytes, bounded by what is left.
  std::string bytes(std::uint64_t len) {
    if (!ok || len > n) {
      ok = false;
      return {};
    }
    std::string s(reinterpret_cast<const char*>(p), static_cast<std::size_t>(len));
    p += len;
    n -= static_cast<std::size_t>(len);
    return s;
  }
  std::string str() { return bytes(u32()); }
  Cursor sub(std::uint64_t len) {  // the next len bytes as their own cursor
    Cursor c{p, 0, false};
    if (!ok || len > n) {
      ok = false;
      return c;
    }
    c = Cursor{p, static_cast<std::size_t>(len)};
    p += len;
    n -= static_cast<std::size_t>(len);
    return c;
  }
  KeyValues map() {
    KeyValues kv;
    Cursor m = sub(u32());
    while (ok && m.ok && m.left() > 0) {
      std::string k = m.str();
      std::string v = m.str();
      if (m.ok) kv.emplace_back(std::move(k), std::move(v));
    }
    if (!m.ok) ok = false;
    return kv;
  }
};

}  // namespace aware::mcap::wire
