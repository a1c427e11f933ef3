// A small MCAP writer and reader (the open container format Foxglove reads), written from the
// specification (mcap.dev/spec, major version 0). The writer puts messages in uncompressed chunks,
// each followed by its message indexes, and ends the file with a summary (schemas, channels, chunk,
// attachment and metadata indexes, statistics), summary offsets and CRCs. The reader walks the file
// from the start, checks every length against the bytes that are there, every chunk's and the data
// section's CRC, and stops cleanly at the end of the last complete chunk of a truncated file.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace aware::mcap {

using KeyValues = std::vector<std::pair<std::string, std::string>>;

struct Schema {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};

struct Channel {
  std::uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
  KeyValues metadata;
};

struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0, publish_time_ns = 0;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

struct Attachment {
  std::uint64_t log_time_ns = 0, create_time_ns = 0;
  std::string name, media_type, data;
};

class Writer {
 public:
  struct Options {
    std::string profile;                    // "" (not ROS): our channels are JSON
    std::string library = "aware-rt";
    std::size_t chunk_bytes = 1u << 20;     // a chunk closes at this many bytes of records ...
    std::uint64_t chunk_span_ns = 1000000000;  // ... or this much log time: a crash loses at most this
  };
  Writer() = default;
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  ~Writer();

  bool open(const std::string& path, const Options& opt, std::string* error);
  bool is_open() const { return file_ != nullptr; }
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const KeyValues& metadata = {});
  // Sequence numbers count per channel from 1.
  bool write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns, const void* data,
             std::size_t size);
  bool write(std::uint16_t channel_id, std::uint64_t log_time_ns, const std::string& data) {
    return write(channel_id, log_time_ns, log_time_ns, data.data(), data.size());
  }
  bool add_metadata(const std::string& name, const KeyValues& kv);
  bool add_attachment(const Attachment& a);
  // Closes the open chunk, writes the data end, the summary and the footer. After an error the
  // file is kept up to its last complete chunk.
  bool close(std::string* error);

  std::uint64_t bytes() const { return offset_ + chunk_.size(); }
  std::uint64_t messages() const { return message_count_; }
  std::uint32_t chunks() const { return chunk_count_; }
  const std::string& error() const { return error_; }

 private:
  struct ChunkIndex {
    std::uint64_t start_ns, end_ns, offset, length, index_length, records_size;
    std::vector<std::pair<std::uint16_t, std::uint64_t>> index_offsets;
  };
  struct Indexed {
    std::uint64_t offset, length;
  };
  bool put(const std::string& bytes);  // to the file, through the data section's CRC
  bool flush_chunk();

  std::FILE* file_ = nullptr;
  std::string path_, error_;
  Options opt_;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::string chunk_;  // the open chunk's records
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  bool chunk_has_messages_ = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;  // channel -> (time, offset)
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<std::pair<Indexed, Attachment>> attachments_;  // without their data ...
  std::vector<std::uint64_t> attachment_sizes_;               // ... kept as its size
  std::vector<std::pair<Indexed, std::string>> metadata_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::vector<std::uint32_t> sequence_;
  std::uint64_t message_count_ = 0, first_ns_ = 0, last_ns_ = 0;
  std::uint32_t chunk_count_ = 0;
};

// What a read found. complete: magic, data end and footer all there and every CRC right.
struct ReadReport {
  bool complete = false;
  bool truncated = false;        // the file ends inside a record: read up to the last complete chunk
  std::uint64_t file_bytes = 0, read_bytes = 0;  // read_bytes: up to the end of the last complete record
  std::uint64_t messages = 0, chunks = 0, chunk_crc_errors = 0;
  bool data_crc_checked = false, data_crc_ok = false, summary_crc_checked = false, summary_crc_ok = false;
  bool have_statistics = false;
  std::uint64_t statistics_messages = 0;  // the summary's own count (have_statistics)
  std::map<std::uint16_t, std::uint64_t> statistics_channel_counts;
  std::string library, profile;
  std::string problem;           // why the read stopped early or what was wrong (empty: nothing)
};

struct ReadHandlers {
  std::function<void(const Schema&)> schema;
  std::function<void(const Channel&)> channel;
  std::function<bool(const Message&)> message;  // false stops the read
  std::function<void(const std::string& name, const KeyValues&)> metadata;
  std::function<void(const Attachment&)> attachment;
};

// Reads PATH from the start. False with *error only when it is not an MCAP file at all (bad magic,
// unreadable); a damaged or truncated file reads up to the damage and says so in the report.
// Messages come in file order; a chunk whose CRC is wrong is skipped whole.
bool read_file(const std::string& path, const ReadHandlers& h, ReadReport* report, std::string* error);
// The same from an open stream of `size` bytes (the fuzz target reads from memory).
bool read_stream(std::FILE* f, std::uint64_t size, const ReadHandlers& h, ReadReport* report, std::string* error);

}  // namespace aware::mcap
