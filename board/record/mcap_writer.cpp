#include <cstring>

#include "core/crc.hpp"
#include "board/record/mcap.hpp"
#include "board/record/mcap_wire.hpp"

namespace aware::mcap {

using namespace wire;

Writer::~Writer() {
  std::string ignored;
  if (file_ != nullptr) (void)close(&ignored);
}

bool Writer::put(const std::string& bytes) {
  if (file_ == nullptr) return false;
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    error_ = path_ + ": write failed";
    return false;
  }
  data_crc_ = crc32(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), data_crc_);
  offset_ += bytes.size();
  return true;
}

bool Writer::open(const std::string& path, const Options& opt, std::string* error) {
  path_ = path;
  opt_ = opt;
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr) {
    *error = path + ": cannot create the recording";
    return false;
  }
  std::string header;
  put_string(&header, opt.profile);
  put_string(&header, opt.library);
  if (!put(std::string(kMagic, sizeof kMagic)) || !put(record(kOpHeader, header))) {
    *error = error_;
    return false;
  }
  return true;
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  Schema s{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data};
  schemas_.push_back(s);
  (void)put(record(kOpSchema, schema_body(s)));  // in the data section, before any chunk that uses it
  return s.id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic,
                                  const std::string& message_encoding, const KeyValues& metadata) {
  Channel c{static_cast<std::uint16_t>(channels_.size()), schema_id, topic, message_encoding, metadata};
  channels_.push_back(c);
  sequence_.push_back(0);
  (void)put(record(kOpChannel, channel_body(c)));
  return c.id;
}

bool Writer::write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                   const void* data, std::size_t size) {
  if (file_ == nullptr || channel_id >= channels_.size()) return false;
  if (chunk_has_messages_ && (chunk_.size() >= opt_.chunk_bytes || log_time_ns >= chunk_start_ns_ + opt_.chunk_span_ns) &&
      !flush_chunk()) {
    return false;
  }
  std::string body;
  put_u16(&body, channel_id);
  put_u32(&body, ++sequence_[channel_id]);
  put_u64(&body, log_time_ns);
  put_u64(&body, publish_time_ns);
  body.append(static_cast<const char*>(data), size);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  chunk_ += record(kOpMessage, body);
  if (!chunk_has_messages_) {
    chunk_start_ns_ = chunk_end_ns_ = log_time_ns;
    chunk_has_messages_ = true;
  }
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  if (message_count_ == 0) first_ns_ = last_ns_ = log_time_ns;
  first_ns_ = std::min(first_ns_, log_time_ns);
  last_ns_ = std::max(last_ns_, log_time_ns);
  ++message_count_;
  ++channel_counts_[channel_id];
  return true;
}

bool Writer::flush_chunk() {
  if (chunk_.empty()) return true;
  std::string body;
  put_u64(&body, chunk_start_ns_);
  put_u64(&body, chunk_end_ns_);
  put_u64(&body, chunk_.size());
  put_u32(&body, crc32(reinterpret_cast<const std::uint8_t*>(chunk_.data()), chunk_.size()));
  put_string(&body, "");  // uncompressed
  put_u64(&body, chunk_.size());
  body += chunk_;
  ChunkIndex ci{chunk_start_ns_, chunk_end_ns_, offset_, 0, 0, chunk_.size(), {}};
  const std::string rec = record(kOpChunk, body);
  ci.length = rec.size();
  if (!put(rec)) return false;
  const std::uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string mi;
    put_u16(&mi, channel);
    put_u32(&mi, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      put_u64(&mi, t);
      put_u64(&mi, off);
    }
    ci.index_offsets.emplace_back(channel, offset_);
    if (!put(record(kOpMessageIndex, mi))) return false;
  }
  ci.index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(ci));
  ++chunk_count_;
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
  if (std::fflush(file_) != 0) {  // on disk now: a crash later keeps this chunk
    error_ = path_ + ": write failed";
    return false;
  }
  return true;
}

bool Writer::add_metadata(const std::string& name, const KeyValues& kv) {
  if (file_ == nullptr || !flush_chunk()) return false;
  std::string body;
  put_string(&body, name);
  put_map(&body, kv);
  const std::string rec = record(kOpMetadata, body);
  metadata_.push_back({{offset_, rec.size()}, name});
  return put(rec);
}

bool Writer::add_attachment(const Attachment& a) {
  if (file_ == nullptr || !flush_chunk()) return false;  // attachments never sit inside a chunk
  std::string body;
  put_u64(&body, a.log_time_ns);
  put_u64(&body, a.create_time_ns);
  put_string(&body, a.name);
  put_string(&body, a.media_type);
  put_u64(&body, a.data.size());
  body += a.data;
  put_u32(&body, crc32(reinterpret_cast<const std::uint8_t*>(body.data()), body.size()));
  const std::string rec = record(kOpAttachment, body);
  Attachment kept = a;
  kept.data = std::string();
  attachments_.push_back({{offset_, rec.size()}, kept});
  attachment_sizes_.push_back(a.data.size());
  return put(rec);
}

bool Writer::close(std::string* error) {
  if (file_ == nullptr) return true;
  bool ok = flush_chunk();
  if (ok) {
    std::string de;
    put_u32(&de, data_crc_);
    ok = put(record(kOpDataEnd, de));
  }
  if (ok) {
    // The summary, grouped by opcode, and an offset record per group.
    const std::uint64_t summary_start = offset_;
    std::uint32_t summary_crc = 0;
    std::string summary, offsets;
    const auto group = [&](std::uint8_t op, const std::string& records) {
      if (records.empty()) return;
      std::string so;
      put_u8(&so, op);
      put_u64(&so, summary_start + summary.size());
      put_u64(&so, records.size());
      offsets += record(kOpSummaryOffset, so);
      summary += records;
    };
    std::string g;
    for (const Schema& s : schemas_) g += record(kOpSchema, schema_body(s));
    group(kOpSchema, g);
    g.clear();
    for (const Channel& c : channels_) g += record(kOpChannel, channel_body(c));
    group(kOpChannel, g);
    g.clear();
    for (const ChunkIndex& ci : chunk_indexes_) {
      std::string b;
      put_u64(&b, ci.start_ns);
      put_u64(&b, ci.end_ns);
      put_u64(&b, ci.offset);
      put_u64(&b, ci.length);
      put_u32(&b, static_cast<std::uint32_t>(ci.index_offsets.size() * 10));
      for (const auto& [ch, off] : ci.index_offsets) {
        put_u16(&b, ch);
        put_u64(&b, off);
      }
      put_u64(&b, ci.index_length);
      put_string(&b, "");
      put_u64(&b, ci.records_size);
      put_u64(&b, ci.records_size);
      g += record(kOpChunkIndex, b);
    }
    group(kOpChunkIndex, g);
    g.clear();
    for (std::size_t i = 0; i < attachments_.size(); ++i) {
      const auto& [at, a] = attachments_[i];
      std::string b;
      put_u64(&b, at.offset);
      put_u64(&b, at.length);
      put_u64(&b, a.log_time_ns);
      put_u64(&b, a.create_time_ns);
      put_u64(&b, attachment_sizes_[i]);
      put_string(&b, a.name);
      put_string(&b, a.media_type);
      g += record(kOpAttachmentIndex, b);
    }
    group(kOpAttachmentIndex, g);
    g.clear();
    for (const auto& [at, name] : metadata_) {
      std::string b;
      put_u64(&b, at.offset);
      put_u64(&b, at.length);
      put_string(&b, name);
      g += record(kOpMetadataIndex, b);
    }
    group(kOpMetadataIndex, g);
    g.clear();
    {
      std::string b;
      put_u64(&b, message_count_);
      put_u16(&b, static_cast<std::uint16_t>(schemas_.size()));
      put_u32(&b, static_cast<std::uint32_t>(channels_.size()));
      put_u32(&b, static_cast<std::uint32_t>(attachments_.size()));
      put_u32(&b, static_cast<std::uint32_t>(metadata_.size()));
      put_u32(&b, chunk_count_);
      put_u64(&b, first_ns_);
      put_u64(&b, last_ns_);
      put_u32(&b, static_cast<std::uint32_t>(channel_counts_.size() * 10));
      for (const auto& [ch, n] : channel_counts_) {
        put_u16(&b, ch);
        put_u64(&b, n);
      }
      g += record(kOpStatistics, b);
    }
    group(kOpStatistics, g);
    const std::uint64_t offsets_start = summary_start + summary.size();
    std::string footer_head;
    put_u8(&footer_head, kOpFooter);
    put_u64(&footer_head, 20);
    put_u64(&footer_head, summary_start);
    put_u64(&footer_head, offsets_start);
    const std::string covered = summary + offsets + footer_head;
    summary_crc = crc32(reinterpret_cast<const std::uint8_t*>(covered.data()), covered.size());
    std::string tail = covered;
    put_u32(&tail, summary_crc);
    tail.append(kMagic, sizeof kMagic);
    ok = put(tail);
  }
  if (std::fclose(file_) != 0) ok = false;
  file_ = nullptr;
  if (!ok) *error = error_.empty() ? path_ + ": write failed" : error_;
  return ok;
}

}  // namespace aware::mcap
