#include <sys/stat.h>

#include <cinttypes>
#include <memory>
#include <set>

#include "core/crc.hpp"
#include "board/record/mcap.hpp"
#include "board/record/mcap_wire.hpp"

namespace aware::mcap {
namespace {

using namespace wire;

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

std::string describe(const char* what, std::uint64_t at) {
  char b[160];
  std::snprintf(b, sizeof b, "%s at byte %" PRIu64, what, at);
  return b;
}

class Walker {
 public:
  Walker(const ReadHandlers& h, ReadReport* r) : h_(h), r_(r) {}
  // False: a handler asked to stop.
  bool dispatch(std::uint8_t op, Cursor c, std::uint64_t at, bool in_chunk);

 private:
  bool message(Cursor c);
  bool chunk(Cursor c, std::uint64_t at);

  const ReadHandlers& h_;
  ReadReport* r_;
  std::set<std::uint16_t> schemas_, channels_;
};

bool Walker::message(Cursor c) {
  Message m;
  m.channel_id = c.u16();
  m.sequence = c.u32();
  m.log_time_ns = c.u64();
  m.publish_time_ns = c.u64();
  if (!c.ok) return true;
  m.data = c.p;
  m.size = c.left();
  ++r_->messages;
  return !h_.message || h_.message(m);
}

bool Walker::chunk(Cursor c, std::uint64_t at) {
  (void)c.u64();  // message_start_time
  (void)c.u64();  // message_end_time
  const std::uint64_t uncompressed = c.u64();
  const std::uint32_t crc = c.u32();
  const std::string compression = c.str();
  Cursor records = c.sub(c.u64());
  if (!c.ok) {
    ++r_->chunk_crc_errors;
    r_->problem = describe("a malformed chunk", at);
    return true;
  }
  if (!compression.empty()) {
    r_->problem = describe(("a chunk compressed with '" + compression + "' (this reader reads uncompressed chunks)").c_str(), at);
    return true;
  }
  if (uncompressed != records.left() || (crc != 0 && crc32(records.p, records.left()) != crc)) {
    ++r_->chunk_crc_errors;
    r_->problem = describe("a chunk whose CRC or size is wrong (skipped)", at);
    return true;
  }
  ++r_->chunks;
  while (records.left() > 0) {
    const std::uint8_t op = records.u8();
    Cursor body = records.sub(records.u64());
    if (!records.ok) {
      r_->problem = describe("a chunk whose records overrun it", at);
      return true;
    }
    if (!dispatch(op, body, at, true)) return false;
  }
  return true;
}

bool Walker::dispatch(std::uint8_t op, Cursor c, std::uint64_t at, bool in_chunk) {
  switch (op) {
    case kOpHeader:
      r_->profile = c.str();
      r_->library = c.str();
      return true;
    case kOpSchema: {
      Schema s;
      s.id = c.u16();
      s.name = c.str();
      s.encoding = c.str();
      s.data = c.str();
      if (c.ok && s.id != 0 && schemas_.insert(s.id).second && h_.schema) h_.schema(s);
      return true;
    }
    case kOpChannel: {
      Channel ch;
      ch.id = c.u16();
      ch.schema_id = c.u16();
      ch.topic = c.str();
      ch.message_encoding = c.str();
      ch.metadata = c.map();
      if (c.ok && channels_.insert(ch.id).second && h_.channel) h_.channel(ch);
      return true;
    }
    case kOpMessage:
      return message(c);
    case kOpChunk:
      return in_chunk ? true : chunk(c, at);
    case kOpMetadata: {
      const std::string name = c.str();
      const KeyValues kv = c.map();
      if (c.ok && h_.metadata) h_.metadata(name, kv);
      return true;
    }
    case kOpAttachment: {
      const Cursor whole = c;
      Attachment a;
      a.log_time_ns = c.u64();
      a.create_time_ns = c.u64();
      a.name = c.str();
      a.media_type = c.str();
      a.data = c.bytes(c.u64());
      const std::size_t covered = whole.left() - c.left();
      const std::uint32_t crc = c.u32();
      if (!c.ok) {
        r_->problem = describe("a malformed attachment", at);
      } else if (crc != 0 && crc32(whole.p, covered) != crc) {
        r_->problem = describe(("attachment '" + a.name + "' with a wrong CRC (skipped)").c_str(), at);
      } else if (h_.attachment) {
        h_.attachment(a);
      }
      return true;
    }
    case kOpStatistics: {
      r_->statistics_messages = c.u64();
      (void)c.u16();
      for (int i = 0; i < 4; ++i) (void)c.u32();
      (void)c.u64();
      (void)c.u64();
      Cursor counts = c.sub(c.u32());
      while (c.ok && counts.ok && counts.left() > 0) {
        const std::uint16_t ch = counts.u16();
        const std::uint64_t n = counts.u64();
        if (counts.ok) r_->statistics_channel_counts[ch] = n;
      }
      r_->have_statistics = c.ok && counts.ok;
      return true;
    }
    default:  // indexes, summary offsets, private records: not needed for a read from the start
      return true;
  }
}

}  // namespace

bool read_file(const std::string& path, const ReadHandlers& h, ReadReport* r, std::string* error) {
  *r = ReadReport{};
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
  struct stat st {};
  if (!f || fstat(fileno(f.get()), &st) != 0 || !S_ISREG(st.st_mode)) {
    *error = path + ": cannot read (not a regular file)";
    return false;
  }
  if (!read_stream(f.get(), static_cast<std::uint64_t>(st.st_size), h, r, error)) {
    *error = path + ": " + *error;
    return false;
  }
  return true;
}

bool read_stream(std::FILE* file, std::uint64_t size, const ReadHandlers& h, ReadReport* r, std::string* error) {
  *r = ReadReport{};
  r->file_bytes = size;
  char magic[8];
  if (size < 8 || std::fread(magic, 1, 8, file) != 8 || std::memcmp(magic, kMagic, 8) != 0) {
    *error = "not an MCAP file (no MCAP magic at its start)";
    return false;
  }
  std::uint32_t data_crc = crc32(reinterpret_cast<const std::uint8_t*>(magic), 8);
  std::uint32_t summary_crc = 0;
  bool in_summary = false, first = true;
  std::uint64_t pos = 8;
  r->read_bytes = 8;
  Walker walker(h, r);
  std::string body;
  while (true) {
    if (size - pos < 9) {
      r->truncated = true;
      if (r->problem.empty()) r->problem = describe("the file ends without a footer", pos);
      break;
    }
    std::uint8_t head[9];
    if (std::fread(head, 1, 9, file) != 9) {
      r->truncated = true;
      r->problem = describe("a read error", pos);
      break;
    }
    Cursor hc{head, 9};
    const std::uint8_t op = hc.u8();
    const std::uint64_t len = hc.u64();
    if (op == 0 || (first && op != kOpHeader)) {
      r->problem = describe("a record with an invalid opcode (the file is damaged here)", pos);
      break;
    }
    first = false;
    if (len > size - pos - 9) {
      r->truncated = true;
      char what[160];
      std::snprintf(what, sizeof what, "the file ends inside a record (opcode 0x%02x, %" PRIu64 " bytes, %" PRIu64 " left)",
                    op, len, size - pos - 9);
      r->problem = describe(what, pos);
      break;
    }
    body.resize(static_cast<std::size_t>(len));
    if (len > 0 && std::fread(body.data(), 1, body.size(), file) != body.size()) {
      r->truncated = true;
      r->problem = describe("a read error", pos);
      break;
    }
    const auto* bp = reinterpret_cast<const std::uint8_t*>(body.data());
    if (op == kOpDataEnd) {
      Cursor c{bp, body.size()};
      const std::uint32_t want = c.u32();
      r->data_crc_checked = want != 0;
      r->data_crc_ok = want == 0 || want == data_crc;
      if (!r->data_crc_ok) r->problem = "the data section's CRC is wrong";
      in_summary = true;
    } else if (op == kOpFooter) {
      Cursor c{bp, body.size()};
      const std::uint64_t summary_start = c.u64();
      (void)c.u64();
      summary_crc = crc32(head, 9, summary_crc);
      summary_crc = crc32(bp, body.size() >= 16 ? 16 : body.size(), summary_crc);
      const std::uint32_t want = c.u32();
      r->summary_crc_checked = c.ok && summary_start != 0 && want != 0;
      r->summary_crc_ok = !r->summary_crc_checked || want == summary_crc;
      if (!r->summary_crc_ok) r->problem = "the summary's CRC is wrong";
      char tail[8];
      const bool magic_ok = size - (pos + 9 + len) >= 8 && std::fread(tail, 1, 8, file) == 8 &&
                            std::memcmp(tail, kMagic, 8) == 0;
      if (!magic_ok) {
        r->problem = "the footer is not followed by the MCAP magic";
        r->truncated = size - (pos + 9 + len) < 8;
      }
      r->read_bytes = pos + 9 + len + (magic_ok ? 8 : 0);
      r->complete = c.ok && magic_ok && r->data_crc_ok && r->summary_crc_ok && r->chunk_crc_errors == 0;
      break;
    } else if (in_summary) {
      summary_crc = crc32(head, 9, summary_crc);
      summary_crc = crc32(bp, body.size(), summary_crc);
    } else {
      data_crc = crc32(head, 9, data_crc);
      data_crc = crc32(bp, body.size(), data_crc);
    }
    const bool go_on = walker.dispatch(op, Cursor{bp, body.size()}, pos, false);
    pos += 9 + len;
    r->read_bytes = pos;
    if (!go_on) break;
  }
  return true;
}

}  // namespace aware::mcap
