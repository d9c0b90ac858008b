// An MCAP reader (mcap.dev/spec) for the files McapWriter writes and for other writers' files
// (chunked or not, zstd or uncompressed chunks).
//
// A complete file is read through its summary (schemas, channels, statistics, chunk, attachment
// and metadata indexes) once the footer's summary CRC checks out. A file without a valid footer
// or summary (a recording whose server was killed) is recovered: its records are scanned from
// the start and the scan stops cleanly at the first truncated record, so everything up to the
// last complete chunk is readable. Messages are read chunk by chunk (one or a few chunks in memory
// at a time), each chunk's CRC checked. Errors name the file and the byte offset.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace ttv {

struct McapSchema {
  uint16_t id = 0;
  std::string name;      // "ttvision.v1.BallState" for protobuf schemas
  std::string encoding;  // "protobuf": data is a serialized google.protobuf.FileDescriptorSet
  std::string data;
};

struct McapChannel {
  uint16_t id = 0;
  uint16_t schema_id = 0;  // 0: no schema
  std::string topic;
  std::string message_encoding;
  std::map<std::string, std::string> metadata;
};

struct McapAttachmentInfo {
  uint64_t offset = 0;  // of the Attachment record in the file
  uint64_t length = 0;  // of the whole record
  uint64_t log_time = 0;
  uint64_t create_time = 0;
  uint64_t data_size = 0;
  std::string name;
  std::string media_type;
};

struct McapMetadata {
  std::string name;
  std::map<std::string, std::string> metadata;
};

// A Chunk record (or a Message record outside chunks) in the data section.
struct McapChunkInfo {
  uint64_t offset = 0;  // of the record
  uint64_t length = 0;  // of the whole record
  uint64_t message_start_time = 0;
  uint64_t message_end_time = 0;
  bool loose_message = false;  // a Message record outside chunks
};

struct McapStatistics {
  uint64_t message_count = 0;
  uint32_t schema_count = 0;
  uint32_t channel_count = 0;
  uint32_t attachment_count = 0;
  uint32_t metadata_count = 0;
  uint32_t chunk_count = 0;
  uint64_t message_start_time = 0;  // log_time, ns; 0 when there are no messages
  uint64_t message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
};

// One message. The pointers and the data stay valid until the cursor moves on (ForEachMessage:
// until the callback returns).
struct McapMessageView {
  const McapChannel* channel = nullptr;
  const McapSchema* schema = nullptr;  // nullptr: the channel has no schema
  uint32_t sequence = 0;
  uint64_t log_time = 0;
  uint64_t publish_time = 0;
  std::string_view data;
  uint64_t chunk_offset = 0;  // file offset of the Chunk record holding it (or of the Message)

  const std::string& topic() const { return channel->topic; }
  std::string_view schema_name() const { return schema ? std::string_view(schema->name) : ""; }
};

enum class McapReadOrder {
  kLogTime,  // by log_time (ties in file order), merging chunks whose time ranges overlap
  kFile,     // as stored
};

class McapReader;

// Pulls messages one at a time. Reads one chunk at a time (kFile), or the chunks whose time
// ranges overlap (kLogTime). The reader must outlive it.
class McapMessageCursor {
 public:
  ~McapMessageCursor();
  // False at the end or on an error (then status() says which).
  bool Next(McapMessageView* view);
  const Status& status() const;

 private:
  friend class McapReader;
  struct Impl;
  explicit McapMessageCursor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class McapReader {
 public:
  // Opens `path`, checks the magic and the Header, reads the summary when the footer and the
  // summary CRC are valid, else scans the data section (recovery). Fails when the file is not an
  // MCAP file or has no complete Header.
  static Result<std::unique_ptr<McapReader>> Open(const std::string& path);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  const std::string& path() const;
  uint64_t file_size() const;
  const std::string& profile() const;
  const std::string& library() const;

  // True when the summary was used (the file is complete and its summary CRC checks out).
  bool summary_used() const;
  // True when the file is incomplete (no DataEnd or footer: a writer that never closed it) and
  // was read up to its last complete record.
  bool recovered() const;
  // Why the summary was not used or where the scan stopped; empty for a clean file.
  const std::string& note() const;

  const std::vector<McapSchema>& schemas() const;
  const std::vector<McapChannel>& channels() const;
  const McapSchema* FindSchema(uint16_t id) const;
  const McapChannel* FindChannel(uint16_t id) const;
  const McapChannel* FindChannel(std::string_view topic) const;  // the first with that topic
  // From the summary, or counted during the scan.
  const McapStatistics& statistics() const;
  uint64_t MessageCount(std::string_view topic) const;

  // In file order.
  std::vector<McapChunkInfo> chunks() const;

  const std::vector<McapAttachmentInfo>& attachments() const;
  const McapAttachmentInfo* FindAttachment(std::string_view name) const;  // the first
  // Reads an attachment's data, checking its CRC.
  Result<std::string> ReadAttachment(const McapAttachmentInfo& attachment) const;
  const std::vector<McapMetadata>& metadata() const;
  const McapMetadata* FindMetadata(std::string_view name) const;  // the first

  std::unique_ptr<McapMessageCursor> Messages(McapReadOrder order = McapReadOrder::kLogTime) const;
  // Calls `visit` for every message; stops early (returning OK) when `visit` returns false.
  Status ForEachMessage(const std::function<bool(const McapMessageView&)>& visit,
                        McapReadOrder order = McapReadOrder::kLogTime) const;

  // Checks every CRC in the file: the data section's (in DataEnd), each chunk's, each
  // attachment's and the summary's. The first mismatch names its offset.
  Status Verify() const;

  struct Impl;

 private:
  explicit McapReader(std::unique_ptr<Impl> impl);
  static std::unique_ptr<McapMessageCursor> MakeCursor(const Impl* reader, McapReadOrder order);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttv
