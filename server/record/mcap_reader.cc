#include "record/mcap_reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <queue>

#include "record/crc32.h"
#include "record/mcap_format.h"

namespace ttv {

using namespace mcap;  // NOLINT: the record layout's names

namespace {

// Chunks (and the rare Message outside a chunk) as the message cursors see them.
struct ChunkRef {
  uint64_t offset = 0;  // of the record
  uint64_t length = 0;  // of the whole record, opcode and length included
  uint64_t start_time = 0;
  uint64_t end_time = 0;
  uint64_t messages = 0;  // counted (scan) or unknown (summary: 0)
  bool loose_message = false;
};

// A decompressed chunk larger than this is taken as corrupt (McapWriter's are chunk_size plus
// one message).
constexpr uint64_t kMaxChunkBytes = uint64_t{2} << 30;

std::string OpcodeName(uint8_t opcode) {
  switch (opcode) {
    case kHeader:
      return "Header";
    case kFooter:
      return "Footer";
    case kSchema:
      return "Schema";
    case kChannel:
      return "Channel";
    case kMessage:
      return "Message";
    case kChunk:
      return "Chunk";
    case kMessageIndex:
      return "MessageIndex";
    case kChunkIndex:
      return "ChunkIndex";
    case kAttachment:
      return "Attachment";
    case kAttachmentIndex:
      return "AttachmentIndex";
    case kStatistics:
      return "Statistics";
    case kMetadata:
      return "Metadata";
    case kMetadataIndex:
      return "MetadataIndex";
    case kSummaryOffset:
      return "SummaryOffset";
    case kDataEnd:
      return "DataEnd";
    default:
      return StrCat("opcode 0x", std::hex, static_cast<int>(opcode));
  }
}

bool ParseSchema(std::string_view content, McapSchema* schema) {
  FieldReader in(content);
  schema->id = in.U16();
  schema->name = in.String();
  schema->encoding = in.String();
  schema->data = std::string(in.Bytes(in.U32()));
  return in.ok();
}

bool ParseChannel(std::string_view content, McapChannel* channel) {
  FieldReader in(content);
  channel->id = in.U16();
  channel->schema_id = in.U16();
  channel->topic = in.String();
  channel->message_encoding = in.String();
  channel->metadata = in.StringMap();
  return in.ok();
}

bool ParseMetadata(std::string_view content, McapMetadata* metadata) {
  FieldReader in(content);
  metadata->name = in.String();
  metadata->metadata = in.StringMap();
  return in.ok();
}

// The Attachment record's fields; `data` and `crc` point into `content`.
bool ParseAttachment(std::string_view content,
                     McapAttachmentInfo* info,
                     std::string_view* data,
                     uint32_t* crc,
                     size_t* crc_covered) {
  FieldReader in(content);
  info->log_time = in.U64();
  info->create_time = in.U64();
  info->name = in.String();
  info->media_type = in.String();
  *data = in.Bytes(in.U64());
  info->data_size = data->size();
  *crc_covered = in.position();
  *crc = in.U32();
  return in.ok();
}

struct ChunkHeader {
  uint64_t start_time = 0;
  uint64_t end_time = 0;
  uint64_t uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;
  std::string compression;
  uint64_t records_size = 0;
  size_t records_at = 0;  // within the record content
};

bool ParseChunkHeader(std::string_view content, ChunkHeader* header) {
  FieldReader in(content);
  header->start_time = in.U64();
  header->end_time = in.U64();
  header->uncompressed_size = in.U64();
  header->uncompressed_crc = in.U32();
  header->compression = in.String();
  header->records_size = in.U64();
  header->records_at = in.position();
  return in.ok();
}

}  // namespace

struct McapReader::Impl {
  std::string path;
  int fd = -1;
  uint64_t size = 0;
  std::string profile;
  std::string library;
  bool summary_used = false;
  bool recovered = false;
  bool complete = false;  // DataEnd, footer and trailing magic are there
  std::string note;

  std::vector<McapSchema> schemas;
  std::vector<McapChannel> channels;
  McapStatistics stats;
  bool have_stats = false;
  std::vector<McapAttachmentInfo> attachments;
  std::vector<McapMetadata> metadata;
  std::vector<ChunkRef> chunks;

  uint64_t data_start = 0;       // after the Header
  uint64_t data_end_offset = 0;  // of the DataEnd record; 0 when not known
  uint64_t footer_offset = 0;    // 0 when there is no valid footer
  uint64_t summary_start = 0;
  uint64_t summary_offset_start = 0;
  uint32_t summary_crc = 0;
  bool summary_crc_bad = false;

  ~Impl() {
    if (fd >= 0) ::close(fd);
  }

  Status Error(uint64_t offset, std::string_view message) const {
    return Status::Invalid(StrCat(path, ": offset ", offset, ": ", message));
  }

  Status ReadAt(uint64_t offset, uint64_t length, std::string* out) const {
    if (offset > size || length > size - offset) {
      return Error(
          offset, StrCat("read of ", length, " bytes past the end of the file (", size, " bytes)"));
    }
    out->resize(length);
    uint64_t done = 0;
    while (done < length) {
      const ssize_t n =
          ::pread(fd, out->data() + done, length - done, static_cast<off_t>(offset + done));
      if (n < 0) {
        if (errno == EINTR) continue;
        return Error(offset + done, StrCat("read failed: ", std::strerror(errno)));
      }
      if (n == 0) return Error(offset + done, "unexpected end of file");
      done += static_cast<uint64_t>(n);
    }
    return Status::Ok();
  }

  const McapSchema* FindSchema(uint16_t id) const {
    for (const McapSchema& s : schemas) {
      if (s.id == id) return &s;
    }
    return nullptr;
  }
  const McapChannel* FindChannel(uint16_t id) const {
    for (const McapChannel& c : channels) {
      if (c.id == id) return &c;
    }
    return nullptr;
  }
  void AddSchema(McapSchema schema) {
    if (schema.id != 0 && FindSchema(schema.id) == nullptr) schemas.push_back(std::move(schema));
  }
  void AddChannel(McapChannel channel) {
    if (FindChannel(channel.id) == nullptr) channels.push_back(std::move(channel));
  }

  // The records of a chunk, decompressed and CRC-checked; for a Message outside chunks, that
  // record itself.
  Status LoadChunk(const ChunkRef& chunk, std::string* records) const {
    std::string raw;
    TTV_RETURN_IF_ERROR(ReadAt(chunk.offset, chunk.length, &raw));
    if (chunk.loose_message) {
      *records = std::move(raw);
      return Status::Ok();
    }
    if (static_cast<uint8_t>(raw[0]) != kChunk) {
      return Error(chunk.offset,
                   "expected a Chunk record, found " + OpcodeName(static_cast<uint8_t>(raw[0])));
    }
    const std::string_view content = std::string_view(raw).substr(kRecordPrefix);
    ChunkHeader header;
    if (!ParseChunkHeader(content, &header) ||
        header.records_size > content.size() - header.records_at) {
      return Error(chunk.offset, "malformed Chunk record");
    }
    const std::string_view stored = content.substr(header.records_at, header.records_size);
    if (header.uncompressed_size > kMaxChunkBytes) {
      return Error(chunk.offset,
                   StrCat("chunk claims ", header.uncompressed_size, " uncompressed bytes"));
    }
    if (header.compression.empty()) {
      if (stored.size() != header.uncompressed_size) {
        return Error(chunk.offset, "uncompressed chunk size does not match its header");
      }
      records->assign(stored);
    } else if (header.compression == "zstd") {
      // The frame says its size (McapWriter's always do): a damaged header allocates nothing.
      const unsigned long long frame_size = ZSTD_getFrameContentSize(stored.data(), stored.size());
      if (frame_size == ZSTD_CONTENTSIZE_ERROR) {
        return Error(chunk.offset, "chunk records are not a zstd frame");
      }
      const bool one_frame =
          ZSTD_findFrameCompressedSize(stored.data(), stored.size()) == stored.size();
      if (frame_size != ZSTD_CONTENTSIZE_UNKNOWN && one_frame &&
          frame_size != header.uncompressed_size) {
        return Error(chunk.offset, StrCat("chunk header says ", header.uncompressed_size,
                                          " uncompressed bytes, its zstd frame ", frame_size));
      }
      records->resize(header.uncompressed_size);
      const size_t n =
          ZSTD_decompress(records->data(), records->size(), stored.data(), stored.size());
      if (ZSTD_isError(n)) {
        return Error(chunk.offset, StrCat("zstd: ", ZSTD_getErrorName(n)));
      }
      if (n != header.uncompressed_size) {
        return Error(chunk.offset, StrCat("chunk decompressed to ", n, " bytes, its header says ",
                                          header.uncompressed_size));
      }
    } else {
      return Error(chunk.offset, "unsupported chunk compression '" + header.compression + "'");
    }
    if (header.uncompressed_crc != 0) {
      const uint32_t crc = Crc32(*records);
      if (crc != header.uncompressed_crc) {
        return Error(chunk.offset, StrCat("chunk CRC mismatch (stored ", header.uncompressed_crc,
                                          ", computed ", crc, ")"));
      }
    }
    return Status::Ok();
  }

  // Reads the footer; true when it and the trailing magic are in place.
  bool ReadFooter() {
    if (size < data_start + kFooterRecordSize + kMagic.size()) return false;
    const uint64_t at = size - kMagic.size() - kFooterRecordSize;
    std::string tail;
    if (!ReadAt(at, kFooterRecordSize + kMagic.size(), &tail).ok()) return false;
    if (std::string_view(tail).substr(kFooterRecordSize) != kMagic) return false;
    FieldReader in(tail);
    if (in.U8() != kFooter || in.U64() != 20) return false;
    summary_start = in.U64();
    summary_offset_start = in.U64();
    summary_crc = in.U32();
    if (!in.ok()) return false;
    if (summary_start > at || summary_offset_start > at) return false;
    if (summary_offset_start != 0 && summary_offset_start < summary_start) return false;
    footer_offset = at;
    return true;
  }

  // Reads the summary section; false (with a note) when it is missing or not usable.
  bool ReadSummary() {
    if (summary_start == 0) {
      note = "no summary section";
      return false;
    }
    std::string summary;
    if (!ReadAt(summary_start, footer_offset + kRecordPrefix + 16 - summary_start, &summary).ok()) {
      note = "summary unreadable";
      return false;
    }
    if (summary_crc != 0) {
      const uint32_t crc = Crc32(summary);
      if (crc != summary_crc) {
        summary_crc_bad = true;
        note = StrCat("summary CRC mismatch at offset ", summary_start, " (stored ", summary_crc,
                      ", computed ", crc, "); read by scanning");
        return false;
      }
    }
    const uint64_t end =
        (summary_offset_start != 0 ? summary_offset_start : footer_offset) - summary_start;
    std::vector<McapSchema> found_schemas;
    std::vector<McapChannel> found_channels;
    std::vector<ChunkRef> found_chunks;
    std::vector<McapAttachmentInfo> found_attachments;
    std::vector<std::pair<uint64_t, uint64_t>> metadata_records;
    bool found_stats = false;
    McapStatistics found;
    size_t at = 0;
    while (at < end) {
      FieldReader head(std::string_view(summary).substr(at, std::min<uint64_t>(9, end - at)));
      const uint8_t opcode = head.U8();
      const uint64_t length = head.U64();
      if (!head.ok() || length > end - at - kRecordPrefix) {
        note = StrCat("malformed summary record at offset ", summary_start + at);
        return false;
      }
      const std::string_view content = std::string_view(summary).substr(at + kRecordPrefix, length);
      FieldReader in(content);
      bool parsed = true;
      switch (opcode) {
        case kSchema: {
          McapSchema schema;
          parsed = ParseSchema(content, &schema);
          found_schemas.push_back(std::move(schema));
          break;
        }
        case kChannel: {
          McapChannel channel;
          parsed = ParseChannel(content, &channel);
          found_channels.push_back(std::move(channel));
          break;
        }
        case kStatistics: {
          found.message_count = in.U64();
          found.schema_count = in.U16();
          found.channel_count = in.U32();
          found.attachment_count = in.U32();
          found.metadata_count = in.U32();
          found.chunk_count = in.U32();
          found.message_start_time = in.U64();
          found.message_end_time = in.U64();
          FieldReader counts(in.Bytes(in.U32()));
          while (counts.ok() && counts.remaining() > 0) {
            const uint16_t channel = counts.U16();
            const uint64_t count = counts.U64();
            if (counts.ok()) found.channel_message_counts[channel] = count;
          }
          parsed = counts.ok();
          found_stats = true;
          break;
        }
        case kChunkIndex: {
          ChunkRef chunk;
          chunk.start_time = in.U64();
          chunk.end_time = in.U64();
          chunk.offset = in.U64();
          chunk.length = in.U64();
          if (in.ok() &&
              (chunk.offset < data_start || chunk.offset > summary_start ||
               chunk.length > summary_start - chunk.offset || chunk.length < kRecordPrefix)) {
            note = StrCat("chunk index at offset ", summary_start + at, " points outside the data");
            return false;
          }
          found_chunks.push_back(chunk);
          break;
        }
        case kAttachmentIndex: {
          McapAttachmentInfo info;
          info.offset = in.U64();
          info.length = in.U64();
          info.log_time = in.U64();
          info.create_time = in.U64();
          info.data_size = in.U64();
          info.name = in.String();
          info.media_type = in.String();
          if (in.ok() &&
              (info.offset > summary_start || info.length > summary_start - info.offset)) {
            note = StrCat("attachment index at offset ", summary_start + at,
                          " points outside the data");
            return false;
          }
          found_attachments.push_back(std::move(info));
          break;
        }
        case kMetadataIndex: {
          const uint64_t offset = in.U64();
          const uint64_t record_length = in.U64();
          if (in.ok() && (offset > summary_start || record_length > summary_start - offset ||
                          record_length < kRecordPrefix)) {
            note =
                StrCat("metadata index at offset ", summary_start + at, " points outside the data");
            return false;
          }
          metadata_records.emplace_back(offset, record_length);
          break;
        }
        default:
          break;  // other and unknown records: not needed
      }
      if (!in.ok() || !parsed) {
        note = StrCat("malformed ", OpcodeName(opcode), " record in the summary at offset ",
                      summary_start + at);
        return false;
      }
      at += kRecordPrefix + length;
    }
    std::vector<McapMetadata> found_metadata;
    for (const auto& [offset, length] : metadata_records) {
      std::string record;
      McapMetadata entry;
      if (!ReadAt(offset, length, &record).ok() || static_cast<uint8_t>(record[0]) != kMetadata ||
          !ParseMetadata(std::string_view(record).substr(kRecordPrefix), &entry)) {
        note = StrCat("metadata index points to no Metadata record at offset ", offset);
        return false;
      }
      found_metadata.push_back(std::move(entry));
    }
    for (McapSchema& s : found_schemas) AddSchema(std::move(s));
    for (McapChannel& c : found_channels) AddChannel(std::move(c));
    std::sort(found_chunks.begin(), found_chunks.end(),
              [](const ChunkRef& a, const ChunkRef& b) { return a.offset < b.offset; });
    chunks = std::move(found_chunks);
    attachments = std::move(found_attachments);
    metadata = std::move(found_metadata);
    if (found_stats) {
      stats = std::move(found);
      have_stats = true;
    }
    // DataEnd sits right before the summary.
    const uint64_t data_end_at = summary_start - kDataEndRecordSize;
    std::string data_end;
    if (summary_start >= data_start + kDataEndRecordSize &&
        ReadAt(data_end_at, kDataEndRecordSize, &data_end).ok() &&
        static_cast<uint8_t>(data_end[0]) == kDataEnd) {
      data_end_offset = data_end_at;
    }
    return true;
  }

  // Scans the data section record by record from the start; stops cleanly at the first
  // truncated record. Returns an error only for a file that cannot be read at all.
  Status Scan() {
    schemas.clear();
    channels.clear();
    attachments.clear();
    metadata.clear();
    chunks.clear();
    std::string record;
    uint64_t at = data_start;
    std::map<uint16_t, uint64_t> pending_counts;  // message indexes after the last chunk
    bool after_chunk = false;
    std::vector<bool> counted;  // per chunk: counts from its message indexes
    auto commit_counts = [&] {
      if (!after_chunk) return;
      uint64_t total = 0;
      for (const auto& [channel, count] : pending_counts) {
        stats.channel_message_counts[channel] += count;
        total += count;
      }
      chunks.back().messages = total;
      counted.back() = true;
      pending_counts.clear();
      after_chunk = false;
    };
    std::string stop;
    for (;;) {
      if (at == size) {
        stop = StrCat("the file ends at offset ", at, " without a DataEnd record (not closed)");
        break;
      }
      if (size - at < kRecordPrefix) {
        stop = StrCat("truncated record at offset ", at, " (", size - at, " bytes left)");
        break;
      }
      TTV_RETURN_IF_ERROR(ReadAt(at, kRecordPrefix, &record));
      FieldReader head(record);
      const uint8_t opcode = head.U8();
      const uint64_t length = head.U64();
      if (opcode == 0 && length == 0) {
        stop = StrCat("zero bytes from offset ", at);
        break;
      }
      if (length > size - at - kRecordPrefix) {
        // A record started after the last chunk's message indexes: those are complete.
        if (opcode != kMessageIndex) commit_counts();
        stop = StrCat("truncated ", OpcodeName(opcode), " record at offset ", at, " (", length,
                      " bytes, ", size - at - kRecordPrefix, " left)");
        break;
      }
      if (opcode != kMessageIndex) commit_counts();
      const uint64_t record_length = kRecordPrefix + length;
      bool data_end = false;
      bool bad = false;
      switch (opcode) {
        case kChunk: {
          TTV_RETURN_IF_ERROR(
              ReadAt(at + kRecordPrefix, std::min<uint64_t>(length, 4096), &record));
          ChunkHeader header;
          bad = !ParseChunkHeader(record, &header) ||
                header.records_size > length - header.records_at;
          if (!bad) {
            ChunkRef chunk;
            chunk.offset = at;
            chunk.length = record_length;
            chunk.start_time = header.start_time;
            chunk.end_time = header.end_time;
            chunks.push_back(chunk);
            counted.push_back(false);
            after_chunk = true;
          }
          break;
        }
        case kMessageIndex: {
          TTV_RETURN_IF_ERROR(ReadAt(at + kRecordPrefix, length, &record));
          FieldReader in(record);
          const uint16_t channel = in.U16();
          const uint32_t bytes = in.U32();
          bad = !in.ok() || bytes % 16 != 0;
          if (!bad && after_chunk) pending_counts[channel] += bytes / 16;
          break;
        }
        case kSchema: {
          TTV_RETURN_IF_ERROR(ReadAt(at + kRecordPrefix, length, &record));
          McapSchema schema;
          bad = !ParseSchema(record, &schema);
          if (!bad) AddSchema(std::move(schema));
          break;
        }
        case kChannel: {
          TTV_RETURN_IF_ERROR(ReadAt(at + kRecordPrefix, length, &record));
          McapChannel channel;
          bad = !ParseChannel(record, &channel);
          if (!bad) AddChannel(std::move(channel));
          break;
        }
        case kMessage: {
          TTV_RETURN_IF_ERROR(ReadAt(at + kRecordPrefix, std::min<uint64_t>(length, 22), &record));
          FieldReader in(record);
          const uint16_t channel = in.U16();
          in.U32();
          const uint64_t log_time = in.U64();
          bad = !in.ok();
          if (!bad) {
            ChunkRef loose;
            loose.offset = at;
            loose.length = record_length;
            loose.start_time = loose.end_time = log_time;
            loose.messages = 1;
            loose.loose_message = true;
            chunks.push_back(loose);
            counted.push_back(true);
            ++stats.channel_message_counts[channel];
          }
          break;
        }
        case kAttachment: {
          TTV_RETURN_IF_ERROR(ReadAt(at + kRecordPrefix, length, &record));
          McapAttachmentInfo info;
          std::string_view data;
          uint32_t crc = 0;
          size_t covered = 0;
          bad = !ParseAttachment(record, &info, &data, &crc, &covered);
          if (!bad) {
            info.offset = at;
            info.length = record_length;
            attachments.push_back(std::move(info));
          }
          break;
        }
        case kMetadata: {
          TTV_RETURN_IF_ERROR(ReadAt(at + kRecordPrefix, length, &record));
          McapMetadata entry;
          bad = !ParseMetadata(record, &entry);
          if (!bad) metadata.push_back(std::move(entry));
          break;
        }
        case kDataEnd:
          data_end_offset = at;
          data_end = true;
          break;
        case kFooter:
          data_end = true;  // a file without DataEnd
          break;
        default:
          break;  // records this reader does not need, and unknown ones
      }
      if (bad) {
        stop = StrCat("malformed ", OpcodeName(opcode), " record at offset ", at);
        break;
      }
      at += record_length;
      if (data_end) break;
    }
    complete = stop.empty() && footer_offset != 0;
    recovered = !complete;
    if (!stop.empty()) {
      note = (note.empty() ? "" : note + "; ") + stop + StrCat("; read up to offset ", at);
    } else if (!complete) {
      note = (note.empty() ? "" : note + "; ") + "no valid footer after the data section";
    }

    // Chunks whose message indexes were cut off: count their messages by reading them. The last
    // chunk of a recovered file may be damaged (a power cut can leave zeros): it is dropped.
    for (size_t i = 0; i < chunks.size(); ++i) {
      if (counted[i]) continue;
      std::string records;
      Status loaded = LoadChunk(chunks[i], &records);
      std::map<uint16_t, uint64_t> counts;
      FieldReader in(records);
      while (loaded.ok() && in.remaining() > 0) {
        const uint8_t opcode = in.U8();
        const std::string_view content = in.Bytes(in.U64());
        if (!in.ok()) {
          loaded = Error(chunks[i].offset, "malformed records inside the chunk");
          break;
        }
        if (opcode == kMessage && content.size() >= kMessageHeaderSize) {
          uint16_t channel;
          std::memcpy(&channel, content.data(), 2);
          ++counts[channel];
        }
      }
      if (!loaded.ok()) {
        if (i + 1 == chunks.size() && recovered) {
          note += "; the last chunk is damaged and was left out (" + loaded.message() + ")";
          chunks.pop_back();
          counted.pop_back();
          break;
        }
        return loaded;
      }
      for (const auto& [channel, count] : counts) {
        stats.channel_message_counts[channel] += count;
        chunks[i].messages += count;
      }
    }
    stats.schema_count = static_cast<uint32_t>(schemas.size());
    stats.channel_count = static_cast<uint32_t>(channels.size());
    stats.attachment_count = static_cast<uint32_t>(attachments.size());
    stats.metadata_count = static_cast<uint32_t>(metadata.size());
    stats.chunk_count = 0;
    stats.message_count = 0;
    bool any = false;
    for (const ChunkRef& chunk : chunks) {
      if (!chunk.loose_message) ++stats.chunk_count;
      stats.message_count += chunk.messages;
      if (chunk.messages == 0) continue;
      stats.message_start_time =
          any ? std::min(stats.message_start_time, chunk.start_time) : chunk.start_time;
      stats.message_end_time =
          any ? std::max(stats.message_end_time, chunk.end_time) : chunk.end_time;
      any = true;
    }
    have_stats = true;
    return Status::Ok();
  }
};

// --- Message cursors ---

namespace {

struct LoadedChunk {
  size_t sequence = 0;  // position in the cursor's chunk order
  uint64_t offset = 0;
  std::string records;
  struct Entry {
    uint64_t log_time;
    size_t at;  // of the Message record within `records`
  };
  std::vector<Entry> messages;
  size_t next = 0;
};

struct HeapEntry {
  uint64_t log_time;
  size_t sequence;
  bool operator>(const HeapEntry& other) const {
    return log_time != other.log_time ? log_time > other.log_time : sequence > other.sequence;
  }
};

}  // namespace

struct McapMessageCursor::Impl {
  const McapReader::Impl* reader = nullptr;
  McapReadOrder order = McapReadOrder::kLogTime;
  std::vector<size_t> chunk_order;  // indexes into reader->chunks
  size_t next_chunk = 0;
  Status status;
  bool done = false;
  // Schema and Channel records found inside chunks (other writers put them there).
  std::map<uint16_t, McapSchema> chunk_schemas;
  std::map<uint16_t, McapChannel> chunk_channels;
  std::map<size_t, std::unique_ptr<LoadedChunk>> loaded;  // by sequence
  std::priority_queue<HeapEntry, std::vector<HeapEntry>, std::greater<>> heap;
  std::unique_ptr<LoadedChunk> released;  // the chunk the last view pointed into

  const McapChannel* Channel(uint16_t id) const {
    if (const McapChannel* c = reader->FindChannel(id)) return c;
    const auto it = chunk_channels.find(id);
    return it == chunk_channels.end() ? nullptr : &it->second;
  }
  const McapSchema* Schema(uint16_t id) const {
    if (id == 0) return nullptr;
    if (const McapSchema* s = reader->FindSchema(id)) return s;
    const auto it = chunk_schemas.find(id);
    return it == chunk_schemas.end() ? nullptr : &it->second;
  }

  Status Load(size_t sequence, std::unique_ptr<LoadedChunk>* out) {
    const ChunkRef& ref = reader->chunks[chunk_order[sequence]];
    auto chunk = std::make_unique<LoadedChunk>();
    chunk->sequence = sequence;
    chunk->offset = ref.offset;
    TTV_RETURN_IF_ERROR(reader->LoadChunk(ref, &chunk->records));
    FieldReader in(chunk->records);
    while (in.remaining() > 0) {
      const size_t at = in.position();
      const uint8_t opcode = in.U8();
      const std::string_view content = in.Bytes(in.U64());
      if (!in.ok()) {
        return reader->Error(ref.offset, StrCat("record overruns its chunk at ", at));
      }
      switch (opcode) {
        case kMessage: {
          if (content.size() < kMessageHeaderSize) {
            return reader->Error(ref.offset, StrCat("short Message record at ", at));
          }
          uint64_t log_time;
          std::memcpy(&log_time, content.data() + 6, 8);
          chunk->messages.push_back({log_time, at});
          break;
        }
        case kSchema: {
          McapSchema schema;
          if (!ParseSchema(content, &schema)) {
            return reader->Error(ref.offset, StrCat("malformed Schema record at ", at));
          }
          if (schema.id != 0 && !reader->FindSchema(schema.id)) {
            chunk_schemas.emplace(schema.id, std::move(schema));
          }
          break;
        }
        case kChannel: {
          McapChannel channel;
          if (!ParseChannel(content, &channel)) {
            return reader->Error(ref.offset, StrCat("malformed Channel record at ", at));
          }
          if (!reader->FindChannel(channel.id))
            chunk_channels.emplace(channel.id, std::move(channel));
          break;
        }
        default:
          break;
      }
    }
    if (order == McapReadOrder::kLogTime) {
      std::stable_sort(chunk->messages.begin(), chunk->messages.end(),
                       [](const LoadedChunk::Entry& a, const LoadedChunk::Entry& b) {
                         return a.log_time < b.log_time;
                       });
    }
    *out = std::move(chunk);
    return Status::Ok();
  }

  bool Fill(const LoadedChunk& chunk, size_t index, McapMessageView* view) {
    const LoadedChunk::Entry& entry = chunk.messages[index];
    FieldReader in(std::string_view(chunk.records).substr(entry.at));
    in.U8();
    const uint64_t length = in.U64();
    const uint16_t channel_id = in.U16();
    view->sequence = in.U32();
    view->log_time = in.U64();
    view->publish_time = in.U64();
    view->data = in.Bytes(length - kMessageHeaderSize);
    view->chunk_offset = chunk.offset;
    view->channel = Channel(channel_id);
    if (view->channel == nullptr) {
      status = reader->Error(chunk.offset,
                             StrCat("message on unknown channel ", channel_id, " at ", entry.at));
      return false;
    }
    view->schema = Schema(view->channel->schema_id);
    return true;
  }

  bool NextInFileOrder(McapMessageView* view) {
    for (;;) {
      auto it = loaded.begin();
      if (it != loaded.end() && it->second->next < it->second->messages.size()) {
        LoadedChunk& chunk = *it->second;
        return Fill(chunk, chunk.next++, view);
      }
      if (it != loaded.end()) {
        released = std::move(it->second);
        loaded.erase(it);
      }
      if (next_chunk == chunk_order.size()) return false;
      std::unique_ptr<LoadedChunk> chunk;
      status = Load(next_chunk, &chunk);
      if (!status.ok()) return false;
      loaded.emplace(next_chunk++, std::move(chunk));
    }
  }

  bool NextInLogTimeOrder(McapMessageView* view) {
    // Load every chunk that may hold a message earlier than the earliest one loaded.
    while (next_chunk < chunk_order.size() &&
           (heap.empty() ||
            reader->chunks[chunk_order[next_chunk]].start_time <= heap.top().log_time)) {
      std::unique_ptr<LoadedChunk> chunk;
      status = Load(next_chunk, &chunk);
      if (!status.ok()) return false;
      if (!chunk->messages.empty()) {
        heap.push({chunk->messages.front().log_time, next_chunk});
        loaded.emplace(next_chunk, std::move(chunk));
      }
      ++next_chunk;
    }
    if (heap.empty()) return false;
    const HeapEntry top = heap.top();
    heap.pop();
    LoadedChunk& chunk = *loaded.at(top.sequence);
    const size_t index = chunk.next++;
    if (chunk.next < chunk.messages.size()) {
      heap.push({chunk.messages[chunk.next].log_time, top.sequence});
      return Fill(chunk, index, view);
    }
    released = std::move(loaded.at(top.sequence));
    loaded.erase(top.sequence);
    return Fill(*released, index, view);
  }
};

McapMessageCursor::McapMessageCursor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
McapMessageCursor::~McapMessageCursor() = default;

bool McapMessageCursor::Next(McapMessageView* view) {
  Impl& c = *impl_;
  if (c.done) return false;
  c.released.reset();
  const bool more =
      c.order == McapReadOrder::kFile ? c.NextInFileOrder(view) : c.NextInLogTimeOrder(view);
  if (!more) {
    c.done = true;
    c.loaded.clear();
  }
  return more;
}

const Status& McapMessageCursor::status() const { return impl_->status; }

// --- McapReader ---

McapReader::McapReader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
McapReader::~McapReader() = default;

std::unique_ptr<McapMessageCursor> McapReader::MakeCursor(const Impl* reader, McapReadOrder order) {
  auto cursor = std::make_unique<McapMessageCursor::Impl>();
  cursor->reader = reader;
  cursor->order = order;
  cursor->chunk_order.resize(reader->chunks.size());
  for (size_t i = 0; i < reader->chunks.size(); ++i) cursor->chunk_order[i] = i;
  if (order == McapReadOrder::kLogTime) {
    const std::vector<ChunkRef>& chunks = reader->chunks;
    std::stable_sort(
        cursor->chunk_order.begin(), cursor->chunk_order.end(),
        [&](size_t a, size_t b) { return chunks[a].start_time < chunks[b].start_time; });
  }
  return std::unique_ptr<McapMessageCursor>(new McapMessageCursor(std::move(cursor)));
}

Result<std::unique_ptr<McapReader>> McapReader::Open(const std::string& path) {
  auto impl = std::make_unique<Impl>();
  Impl& r = *impl;
  r.path = path;
  r.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (r.fd < 0) {
    return Status(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kUnavailable,
                  StrCat(path, ": cannot open: ", std::strerror(errno)));
  }
  struct stat st;
  if (::fstat(r.fd, &st) != 0) {
    return Status(StatusCode::kUnavailable, StrCat(path, ": cannot stat: ", std::strerror(errno)));
  }
  if (!S_ISREG(st.st_mode)) return Status::Invalid(path + ": not a regular file");
  r.size = static_cast<uint64_t>(st.st_size);

  std::string bytes;
  if (r.size < kMagic.size() || !r.ReadAt(0, kMagic.size(), &bytes).ok() || bytes != kMagic) {
    return Status::Invalid(path + ": not an MCAP file (no MCAP magic at the start)");
  }
  if (r.size < kMagic.size() + kRecordPrefix ||
      !r.ReadAt(kMagic.size(), kRecordPrefix, &bytes).ok()) {
    return r.Error(kMagic.size(), "truncated before the Header record");
  }
  FieldReader head(bytes);
  const uint8_t opcode = head.U8();
  const uint64_t length = head.U64();
  if (opcode != kHeader) return r.Error(kMagic.size(), "the first record is not a Header");
  if (length > r.size - kMagic.size() - kRecordPrefix) {
    return r.Error(kMagic.size(), "truncated Header record");
  }
  TTV_RETURN_IF_ERROR(r.ReadAt(kMagic.size() + kRecordPrefix, length, &bytes));
  FieldReader header(bytes);
  r.profile = header.String();
  r.library = header.String();
  if (!header.ok()) return r.Error(kMagic.size(), "malformed Header record");
  r.data_start = kMagic.size() + kRecordPrefix + length;

  if (!r.ReadFooter()) {
    r.note = "no valid footer";
  } else if (r.ReadSummary()) {
    r.summary_used = true;
    r.complete = true;
    r.note.clear();
    if (!r.have_stats) {
      // A summary without Statistics (other writers): count by reading the messages once.
      McapStatistics& s = r.stats;
      auto cursor = MakeCursor(&r, McapReadOrder::kFile);
      McapMessageView m;
      bool any = false;
      while (cursor->Next(&m)) {
        ++s.channel_message_counts[m.channel->id];
        ++s.message_count;
        s.message_start_time = any ? std::min(s.message_start_time, m.log_time) : m.log_time;
        s.message_end_time = any ? std::max(s.message_end_time, m.log_time) : m.log_time;
        any = true;
      }
      TTV_RETURN_IF_ERROR(cursor->status());
      s.schema_count = static_cast<uint32_t>(r.schemas.size());
      s.channel_count = static_cast<uint32_t>(r.channels.size());
      s.attachment_count = static_cast<uint32_t>(r.attachments.size());
      s.metadata_count = static_cast<uint32_t>(r.metadata.size());
      s.chunk_count = static_cast<uint32_t>(r.chunks.size());
      r.have_stats = true;
    }
    return std::unique_ptr<McapReader>(new McapReader(std::move(impl)));
  }
  TTV_RETURN_IF_ERROR(r.Scan());
  return std::unique_ptr<McapReader>(new McapReader(std::move(impl)));
}

const std::string& McapReader::path() const { return impl_->path; }
uint64_t McapReader::file_size() const { return impl_->size; }
const std::string& McapReader::profile() const { return impl_->profile; }
const std::string& McapReader::library() const { return impl_->library; }
bool McapReader::summary_used() const { return impl_->summary_used; }
bool McapReader::recovered() const { return impl_->recovered; }
const std::string& McapReader::note() const { return impl_->note; }
const std::vector<McapSchema>& McapReader::schemas() const { return impl_->schemas; }
const std::vector<McapChannel>& McapReader::channels() const { return impl_->channels; }
const McapSchema* McapReader::FindSchema(uint16_t id) const { return impl_->FindSchema(id); }
const McapChannel* McapReader::FindChannel(uint16_t id) const { return impl_->FindChannel(id); }
const McapChannel* McapReader::FindChannel(std::string_view topic) const {
  for (const McapChannel& c : impl_->channels) {
    if (c.topic == topic) return &c;
  }
  return nullptr;
}
const McapStatistics& McapReader::statistics() const { return impl_->stats; }

uint64_t McapReader::MessageCount(std::string_view topic) const {
  uint64_t count = 0;
  for (const McapChannel& c : impl_->channels) {
    if (c.topic != topic) continue;
    const auto it = impl_->stats.channel_message_counts.find(c.id);
    if (it != impl_->stats.channel_message_counts.end()) count += it->second;
  }
  return count;
}

std::vector<McapChunkInfo> McapReader::chunks() const {
  std::vector<McapChunkInfo> out;
  for (const ChunkRef& chunk : impl_->chunks) {
    out.push_back(
        {chunk.offset, chunk.length, chunk.start_time, chunk.end_time, chunk.loose_message});
  }
  return out;
}

const std::vector<McapAttachmentInfo>& McapReader::attachments() const {
  return impl_->attachments;
}
const McapAttachmentInfo* McapReader::FindAttachment(std::string_view name) const {
  for (const McapAttachmentInfo& a : impl_->attachments) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

Result<std::string> McapReader::ReadAttachment(const McapAttachmentInfo& attachment) const {
  std::string record;
  TTV_RETURN_IF_ERROR(impl_->ReadAt(attachment.offset, attachment.length, &record));
  if (record.size() < kRecordPrefix || static_cast<uint8_t>(record[0]) != kAttachment) {
    return impl_->Error(attachment.offset, "expected an Attachment record");
  }
  const std::string_view content = std::string_view(record).substr(kRecordPrefix);
  McapAttachmentInfo info;
  std::string_view data;
  uint32_t crc = 0;
  size_t covered = 0;
  if (!ParseAttachment(content, &info, &data, &crc, &covered)) {
    return impl_->Error(attachment.offset, "malformed Attachment record");
  }
  if (crc != 0) {
    const uint32_t computed = Crc32(content.substr(0, covered));
    if (computed != crc) {
      return impl_->Error(attachment.offset,
                          StrCat("attachment '", info.name, "' CRC mismatch (stored ", crc,
                                 ", computed ", computed, ")"));
    }
  }
  return std::string(data);
}

const std::vector<McapMetadata>& McapReader::metadata() const { return impl_->metadata; }
const McapMetadata* McapReader::FindMetadata(std::string_view name) const {
  for (const McapMetadata& m : impl_->metadata) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

std::unique_ptr<McapMessageCursor> McapReader::Messages(McapReadOrder order) const {
  return MakeCursor(impl_.get(), order);
}

Status McapReader::ForEachMessage(const std::function<bool(const McapMessageView&)>& visit,
                                  McapReadOrder order) const {
  auto cursor = Messages(order);
  McapMessageView view;
  while (cursor->Next(&view)) {
    if (!visit(view)) return Status::Ok();
  }
  return cursor->status();
}

Status McapReader::Verify() const {
  const Impl& r = *impl_;
  if (r.summary_crc_bad) return Status::Invalid(r.path + ": " + r.note);
  if (!r.complete) return Status::Invalid(r.path + ": incomplete file: " + r.note);
  if (r.data_end_offset == 0) return Status::Invalid(r.path + ": no DataEnd record found");
  std::string bytes;
  TTV_RETURN_IF_ERROR(r.ReadAt(r.data_end_offset, kDataEndRecordSize, &bytes));
  FieldReader data_end(bytes);
  if (data_end.U8() != kDataEnd || data_end.U64() != 4) {
    return r.Error(r.data_end_offset, "expected a DataEnd record");
  }
  const uint32_t stored = data_end.U32();
  if (stored != 0) {
    uint32_t crc = kCrc32Init;
    constexpr uint64_t kBlock = 1 << 20;
    for (uint64_t at = 0; at < r.data_end_offset; at += kBlock) {
      TTV_RETURN_IF_ERROR(r.ReadAt(at, std::min(kBlock, r.data_end_offset - at), &bytes));
      crc = Crc32Update(crc, bytes.data(), bytes.size());
    }
    if (Crc32Final(crc) != stored) {
      return r.Error(r.data_end_offset, StrCat("data section CRC mismatch (stored ", stored,
                                               ", computed ", Crc32Final(crc), ")"));
    }
  }
  for (const ChunkRef& chunk : r.chunks) {
    std::string records;
    TTV_RETURN_IF_ERROR(r.LoadChunk(chunk, &records));
  }
  for (const McapAttachmentInfo& attachment : r.attachments) {
    const Result<std::string> data = ReadAttachment(attachment);
    TTV_RETURN_IF_ERROR(data.status());
  }
  return Status::Ok();
}

}  // namespace ttv
