#include "record/mcap_writer.h"

#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <vector>

#include "core/logging.h"
#include "record/crc32.h"
#include "record/mcap_format.h"

#ifndef TTV_VERSION
#define TTV_VERSION "unknown"
#endif

namespace ttv {

using namespace mcap;  // NOLINT: the record layout's names

Status McapWriterOptions::Check() const {
  TTV_OPTION_GE(chunk_size, size_t{1024});
  TTV_OPTION_LE(chunk_size, size_t{1} << 30);
  if (compression != "zstd" && !compression.empty()) {
    return Status::BadField("compression", "must be zstd or empty (none), got " + compression);
  }
  TTV_OPTION_GE(zstd_level, -7);
  TTV_OPTION_LE(zstd_level, 22);
  return Status::Ok();
}

namespace {

struct SchemaRecord {
  uint16_t id = 0;
  std::string name;
  std::string encoding;
  std::string data;
  bool written = false;
};

struct ChannelRecord {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;
  std::map<std::string, std::string> metadata;
  bool written = false;
};

struct ChunkIndexRecord {
  uint64_t message_start_time = 0;
  uint64_t message_end_time = 0;
  uint64_t chunk_start_offset = 0;
  uint64_t chunk_length = 0;
  std::map<uint16_t, uint64_t> message_index_offsets;
  uint64_t message_index_length = 0;
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
};

struct AttachmentIndexRecord {
  uint64_t offset = 0;
  uint64_t length = 0;
  uint64_t log_time = 0;
  uint64_t data_size = 0;
  std::string name;
  std::string media_type;
};

struct MetadataIndexRecord {
  uint64_t offset = 0;
  uint64_t length = 0;
  std::string name;
};

void AppendSchema(std::string* out, const SchemaRecord& s) {
  const size_t at = BeginRecord(out, kSchema);
  PutU16(out, s.id);
  PutString(out, s.name);
  PutString(out, s.encoding);
  PutString(out, s.data);
  EndRecord(out, at);
}

void AppendChannel(std::string* out, const ChannelRecord& c) {
  const size_t at = BeginRecord(out, kChannel);
  PutU16(out, c.id);
  PutU16(out, c.schema_id);
  PutString(out, c.topic);
  PutString(out, c.message_encoding);
  PutStringMap(out, c.metadata);
  EndRecord(out, at);
}

}  // namespace

struct McapWriter::Impl {
  std::string path;
  McapWriterOptions options;
  int fd = -1;
  Status status;
  bool closed = false;
  Status close_status;

  uint64_t offset = 0;             // bytes in the file
  uint32_t data_crc = kCrc32Init;  // over the data section so far (magic included, as the
                                   // reference writers do)
  bool in_data_section = true;
  uint32_t summary_crc = kCrc32Init;
  uint64_t bytes_since_sync = 0;

  std::vector<SchemaRecord> schemas;    // id = index + 1
  std::vector<ChannelRecord> channels;  // id = index + 1

  // The open chunk: uncompressed records, time range, per-channel (log_time, offset) index.
  std::string chunk;
  uint64_t chunk_start_time = 0;
  uint64_t chunk_end_time = 0;
  size_t chunk_messages = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index;
  std::string compressed;
  ZSTD_CCtx* zstd = nullptr;

  std::vector<ChunkIndexRecord> chunk_indexes;
  std::vector<AttachmentIndexRecord> attachment_indexes;
  std::vector<MetadataIndexRecord> metadata_indexes;

  // Statistics.
  uint64_t message_count = 0;
  uint64_t message_start_time = 0;
  uint64_t message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;

  ~Impl() {
    if (zstd != nullptr) ZSTD_freeCCtx(zstd);
    if (fd >= 0) ::close(fd);
  }

  Status Fail(std::string_view what, int error) {
    if (status.ok()) {
      status = Status(StatusCode::kUnavailable,
                      StrCat(path, ": ", what, " at offset ", offset, ": ", std::strerror(error)));
    }
    return status;
  }

  // Writes the pieces back to back, all of them or an error; updates the offset and the CRCs.
  Status WriteAll(std::span<const std::string_view> pieces) {
    if (!status.ok()) return status;
    for (const std::string_view piece : pieces) {
      if (in_data_section) {
        data_crc = Crc32Update(data_crc, piece.data(), piece.size());
      } else {
        summary_crc = Crc32Update(summary_crc, piece.data(), piece.size());
      }
    }
    std::vector<iovec> iov;
    iov.reserve(pieces.size());
    uint64_t total = 0;
    for (const std::string_view piece : pieces) {
      if (piece.empty()) continue;
      iov.push_back({const_cast<char*>(piece.data()), piece.size()});
      total += piece.size();
    }
    size_t first = 0;
    while (first < iov.size()) {
      const int count = static_cast<int>(std::min<size_t>(iov.size() - first, IOV_MAX));
      const ssize_t n = ::writev(fd, iov.data() + first, count);
      if (n < 0) {
        if (errno == EINTR) continue;
        return Fail("write failed", errno);
      }
      if (n == 0) return Fail("write failed", EIO);
      offset += static_cast<uint64_t>(n);
      size_t left = static_cast<size_t>(n);
      while (first < iov.size() && left >= iov[first].iov_len) {
        left -= iov[first].iov_len;
        ++first;
      }
      if (left > 0) {
        iov[first].iov_base = static_cast<char*>(iov[first].iov_base) + left;
        iov[first].iov_len -= left;
      }
    }
    bytes_since_sync += total;
    if (options.sync_bytes > 0 && bytes_since_sync >= options.sync_bytes) {
      bytes_since_sync = 0;
      if (::fdatasync(fd) != 0) return Fail("fdatasync failed", errno);
    }
    return Status::Ok();
  }
  Status WriteAll(std::string_view bytes) { return WriteAll(std::span(&bytes, 1)); }

  Status WriteChannelIfNeeded(uint16_t channel_id) {
    ChannelRecord& channel = channels[channel_id - 1];
    if (channel.written) return Status::Ok();
    std::string records;
    if (channel.schema_id != 0 && !schemas[channel.schema_id - 1].written) {
      AppendSchema(&records, schemas[channel.schema_id - 1]);
    }
    AppendChannel(&records, channel);
    TTV_RETURN_IF_ERROR(WriteAll(records));
    if (channel.schema_id != 0) schemas[channel.schema_id - 1].written = true;
    channel.written = true;
    return Status::Ok();
  }

  Status FlushChunk() {
    if (!status.ok()) return status;
    if (chunk.empty()) return Status::Ok();
    const uint32_t crc = Crc32(chunk);
    std::string_view records = chunk;
    if (options.compression == "zstd") {
      compressed.resize(ZSTD_compressBound(chunk.size()));
      const size_t size = ZSTD_compressCCtx(zstd, compressed.data(), compressed.size(),
                                            chunk.data(), chunk.size(), options.zstd_level);
      if (ZSTD_isError(size)) {
        status =
            Status::Internal(StrCat(path, ": zstd compression failed: ", ZSTD_getErrorName(size)));
        return status;
      }
      records = std::string_view(compressed.data(), size);
    }

    std::string head;
    const size_t at = BeginRecord(&head, kChunk);
    PutU64(&head, chunk_start_time);
    PutU64(&head, chunk_end_time);
    PutU64(&head, chunk.size());
    PutU32(&head, crc);
    PutString(&head, options.compression);
    PutU64(&head, records.size());
    // The length field counts the compressed records that follow this header too.
    const uint64_t length = head.size() - kRecordPrefix + records.size();
    std::memcpy(head.data() + at, &length, 8);

    ChunkIndexRecord index;
    index.message_start_time = chunk_start_time;
    index.message_end_time = chunk_end_time;
    index.chunk_start_offset = offset;
    index.chunk_length = head.size() + records.size();
    index.compressed_size = records.size();
    index.uncompressed_size = chunk.size();

    std::string message_indexes;
    for (const auto& [channel_id, entries] : chunk_index) {
      index.message_index_offsets[channel_id] =
          index.chunk_start_offset + index.chunk_length + message_indexes.size();
      const size_t mi = BeginRecord(&message_indexes, kMessageIndex);
      PutU16(&message_indexes, channel_id);
      PutU32(&message_indexes, static_cast<uint32_t>(entries.size() * 16));
      for (const auto& [log_time, record_offset] : entries) {
        PutU64(&message_indexes, log_time);
        PutU64(&message_indexes, record_offset);
      }
      EndRecord(&message_indexes, mi);
    }
    index.message_index_length = message_indexes.size();

    const std::string_view pieces[] = {head, records, message_indexes};
    TTV_RETURN_IF_ERROR(WriteAll(pieces));
    chunk_indexes.push_back(std::move(index));
    chunk.clear();
    chunk_index.clear();
    chunk_messages = 0;
    chunk_start_time = 0;
    chunk_end_time = 0;
    return Status::Ok();
  }

  Status WriteSummaryAndFooter() {
    TTV_RETURN_IF_ERROR(FlushChunk());
    std::string data_end;
    const size_t at = BeginRecord(&data_end, kDataEnd);
    PutU32(&data_end, Crc32Final(data_crc));
    EndRecord(&data_end, at);
    TTV_RETURN_IF_ERROR(WriteAll(data_end));
    in_data_section = false;

    // The summary, grouped by opcode, each group's place noted for its Summary Offset record.
    const uint64_t summary_start = offset;
    std::string summary;
    struct Group {
      Opcode opcode;
      uint64_t start;
      uint64_t length;
    };
    std::vector<Group> groups;
    auto group = [&](Opcode opcode, const auto& append) {
      const size_t begin = summary.size();
      append();
      if (summary.size() > begin) {
        groups.push_back({opcode, summary_start + begin, summary.size() - begin});
      }
    };
    group(kSchema, [&] {
      for (const SchemaRecord& s : schemas) AppendSchema(&summary, s);
    });
    group(kChannel, [&] {
      for (const ChannelRecord& c : channels) AppendChannel(&summary, c);
    });
    group(kStatistics, [&] {
      const size_t s = BeginRecord(&summary, kStatistics);
      PutU64(&summary, message_count);
      PutU16(&summary, static_cast<uint16_t>(schemas.size()));
      PutU32(&summary, static_cast<uint32_t>(channels.size()));
      PutU32(&summary, static_cast<uint32_t>(attachment_indexes.size()));
      PutU32(&summary, static_cast<uint32_t>(metadata_indexes.size()));
      PutU32(&summary, static_cast<uint32_t>(chunk_indexes.size()));
      PutU64(&summary, message_start_time);
      PutU64(&summary, message_end_time);
      PutU32(&summary, static_cast<uint32_t>(channel_message_counts.size() * 10));
      for (const auto& [channel_id, count] : channel_message_counts) {
        PutU16(&summary, channel_id);
        PutU64(&summary, count);
      }
      EndRecord(&summary, s);
    });
    group(kChunkIndex, [&] {
      for (const ChunkIndexRecord& c : chunk_indexes) {
        const size_t s = BeginRecord(&summary, kChunkIndex);
        PutU64(&summary, c.message_start_time);
        PutU64(&summary, c.message_end_time);
        PutU64(&summary, c.chunk_start_offset);
        PutU64(&summary, c.chunk_length);
        PutU32(&summary, static_cast<uint32_t>(c.message_index_offsets.size() * 10));
        for (const auto& [channel_id, mi_offset] : c.message_index_offsets) {
          PutU16(&summary, channel_id);
          PutU64(&summary, mi_offset);
        }
        PutU64(&summary, c.message_index_length);
        PutString(&summary, options.compression);
        PutU64(&summary, c.compressed_size);
        PutU64(&summary, c.uncompressed_size);
        EndRecord(&summary, s);
      }
    });
    group(kAttachmentIndex, [&] {
      for (const AttachmentIndexRecord& a : attachment_indexes) {
        const size_t s = BeginRecord(&summary, kAttachmentIndex);
        PutU64(&summary, a.offset);
        PutU64(&summary, a.length);
        PutU64(&summary, a.log_time);
        PutU64(&summary, a.log_time);  // create_time
        PutU64(&summary, a.data_size);
        PutString(&summary, a.name);
        PutString(&summary, a.media_type);
        EndRecord(&summary, s);
      }
    });
    group(kMetadataIndex, [&] {
      for (const MetadataIndexRecord& m : metadata_indexes) {
        const size_t s = BeginRecord(&summary, kMetadataIndex);
        PutU64(&summary, m.offset);
        PutU64(&summary, m.length);
        PutString(&summary, m.name);
        EndRecord(&summary, s);
      }
    });
    const uint64_t summary_offset_start = summary_start + summary.size();
    for (const Group& g : groups) {
      const size_t s = BeginRecord(&summary, kSummaryOffset);
      PutU8(&summary, g.opcode);
      PutU64(&summary, g.start);
      PutU64(&summary, g.length);
      EndRecord(&summary, s);
    }
    // Footer: its CRC covers the summary, the summary offsets and the footer up to the CRC.
    std::string footer;
    PutU8(&footer, kFooter);
    PutU64(&footer, 20);
    PutU64(&footer, summary_start);
    PutU64(&footer, summary_offset_start);
    uint32_t crc = Crc32Update(kCrc32Init, summary.data(), summary.size());
    crc = Crc32Update(crc, footer.data(), footer.size());
    PutU32(&footer, Crc32Final(crc));
    footer.append(kMagic);
    const std::string_view pieces[] = {summary, footer};
    TTV_RETURN_IF_ERROR(WriteAll(pieces));
    if (::fdatasync(fd) != 0 && errno != EINVAL) return Fail("fdatasync failed", errno);
    const int fd_to_close = fd;
    fd = -1;
    if (::close(fd_to_close) != 0) return Fail("close failed", errno);
    return Status::Ok();
  }
};

McapWriter::McapWriter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

McapWriter::~McapWriter() {
  if (!impl_->closed) {
    const Status status = Close();
    if (!status.ok()) TTV_LOG(ERROR) << status.ToString();
  }
}

Result<std::unique_ptr<McapWriter>> McapWriter::Create(const std::string& path,
                                                       const McapWriterOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->options = options;
  if (impl->options.library.empty()) impl->options.library = "ttvision " TTV_VERSION;
  impl->fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (impl->fd < 0) {
    return Status(StatusCode::kUnavailable,
                  StrCat(path, ": cannot create: ", std::strerror(errno)));
  }
  if (options.compression == "zstd") {
    impl->zstd = ZSTD_createCCtx();
    if (impl->zstd == nullptr) return Status::Internal(path + ": cannot create a zstd context");
  }
  impl->chunk.reserve(options.chunk_size + (64 << 10));
  std::string head(kMagic);
  const size_t at = BeginRecord(&head, kHeader);
  PutString(&head, impl->options.profile);
  PutString(&head, impl->options.library);
  EndRecord(&head, at);
  TTV_RETURN_IF_ERROR(impl->WriteAll(head));
  return std::unique_ptr<McapWriter>(new McapWriter(std::move(impl)));
}

uint16_t McapWriter::AddSchema(std::string_view name,
                               std::string_view encoding,
                               std::string_view data) {
  TTV_CHECK(impl_->schemas.size() < 0xFFFF) << "too many schemas";
  SchemaRecord schema;
  schema.id = static_cast<uint16_t>(impl_->schemas.size() + 1);
  schema.name = name;
  schema.encoding = encoding;
  schema.data = data;
  impl_->schemas.push_back(std::move(schema));
  return impl_->schemas.back().id;
}

uint16_t McapWriter::AddChannel(std::string_view topic,
                                uint16_t schema_id,
                                std::string_view message_encoding,
                                const std::map<std::string, std::string>& metadata) {
  TTV_CHECK(impl_->channels.size() < 0xFFFF) << "too many channels";
  TTV_CHECK(schema_id <= impl_->schemas.size()) << "unknown schema id " << schema_id;
  ChannelRecord channel;
  channel.id = static_cast<uint16_t>(impl_->channels.size() + 1);
  channel.schema_id = schema_id;
  channel.topic = topic;
  channel.message_encoding = message_encoding;
  channel.metadata = metadata;
  impl_->channels.push_back(std::move(channel));
  return impl_->channels.back().id;
}

Status McapWriter::Write(uint16_t channel,
                         uint32_t sequence,
                         uint64_t log_time,
                         uint64_t publish_time,
                         std::string_view data) {
  return Write(channel, sequence, log_time, publish_time, std::span(&data, 1));
}

Status McapWriter::Write(uint16_t channel,
                         uint32_t sequence,
                         uint64_t log_time,
                         uint64_t publish_time,
                         std::span<const std::string_view> data_parts) {
  Impl& w = *impl_;
  if (!w.status.ok()) return w.status;
  if (w.closed) return Status(StatusCode::kFailedPrecondition, w.path + ": writer is closed");
  if (channel == 0 || channel > w.channels.size()) {
    return Status::Invalid(StrCat(w.path, ": no channel ", channel));
  }
  TTV_RETURN_IF_ERROR(w.WriteChannelIfNeeded(channel));

  uint64_t data_size = 0;
  for (const std::string_view part : data_parts) data_size += part.size();
  const uint64_t record_offset = w.chunk.size();
  PutU8(&w.chunk, kMessage);
  PutU64(&w.chunk, kMessageHeaderSize + data_size);
  PutU16(&w.chunk, channel);
  PutU32(&w.chunk, sequence);
  PutU64(&w.chunk, log_time);
  PutU64(&w.chunk, publish_time);
  for (const std::string_view part : data_parts) w.chunk.append(part);

  w.chunk_index[channel].emplace_back(log_time, record_offset);
  if (w.chunk_messages == 0) {
    w.chunk_start_time = log_time;
    w.chunk_end_time = log_time;
  } else {
    w.chunk_start_time = std::min(w.chunk_start_time, log_time);
    w.chunk_end_time = std::max(w.chunk_end_time, log_time);
  }
  ++w.chunk_messages;
  if (w.message_count == 0) {
    w.message_start_time = log_time;
    w.message_end_time = log_time;
  } else {
    w.message_start_time = std::min(w.message_start_time, log_time);
    w.message_end_time = std::max(w.message_end_time, log_time);
  }
  ++w.message_count;
  ++w.channel_message_counts[channel];

  if (w.chunk.size() >= w.options.chunk_size) return w.FlushChunk();
  return Status::Ok();
}

Status McapWriter::AddAttachment(std::string_view name,
                                 std::string_view media_type,
                                 uint64_t log_time,
                                 std::string_view data) {
  Impl& w = *impl_;
  if (!w.status.ok()) return w.status;
  if (w.closed) return Status(StatusCode::kFailedPrecondition, w.path + ": writer is closed");
  std::string head;
  const size_t at = BeginRecord(&head, kAttachment);
  PutU64(&head, log_time);
  PutU64(&head, log_time);  // create_time
  PutString(&head, name);
  PutString(&head, media_type);
  PutU64(&head, data.size());
  uint32_t crc = Crc32Update(kCrc32Init, head.data() + kRecordPrefix, head.size() - kRecordPrefix);
  crc = Crc32Final(Crc32Update(crc, data.data(), data.size()));
  std::string tail;
  PutU32(&tail, crc);
  const uint64_t length = head.size() - kRecordPrefix + data.size() + tail.size();
  std::memcpy(head.data() + at, &length, 8);

  AttachmentIndexRecord index;
  index.offset = w.offset;
  index.length = kRecordPrefix + length;
  index.log_time = log_time;
  index.data_size = data.size();
  index.name = name;
  index.media_type = media_type;
  const std::string_view pieces[] = {head, data, tail};
  TTV_RETURN_IF_ERROR(w.WriteAll(pieces));
  w.attachment_indexes.push_back(std::move(index));
  return Status::Ok();
}

Status McapWriter::AddMetadata(std::string_view name,
                               const std::map<std::string, std::string>& metadata) {
  Impl& w = *impl_;
  if (!w.status.ok()) return w.status;
  if (w.closed) return Status(StatusCode::kFailedPrecondition, w.path + ": writer is closed");
  std::string record;
  const size_t at = BeginRecord(&record, kMetadata);
  PutString(&record, name);
  PutStringMap(&record, metadata);
  EndRecord(&record, at);
  MetadataIndexRecord index;
  index.offset = w.offset;
  index.length = record.size();
  index.name = name;
  TTV_RETURN_IF_ERROR(w.WriteAll(record));
  w.metadata_indexes.push_back(std::move(index));
  return Status::Ok();
}

Status McapWriter::Flush() {
  if (impl_->closed) return impl_->close_status;
  return impl_->FlushChunk();
}

Status McapWriter::Close() {
  Impl& w = *impl_;
  if (w.closed) return w.close_status;
  w.closed = true;
  w.close_status = w.status.ok() ? w.WriteSummaryAndFooter() : w.status;
  if (w.fd >= 0) {
    ::close(w.fd);
    w.fd = -1;
  }
  return w.close_status;
}

const std::string& McapWriter::path() const { return impl_->path; }
uint64_t McapWriter::bytes_written() const { return impl_->offset; }
uint64_t McapWriter::messages_written() const { return impl_->message_count; }
const Status& McapWriter::status() const { return impl_->status; }

}  // namespace ttv
