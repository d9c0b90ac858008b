// An MCAP writer (mcap.dev/spec): schemas, channels, messages in zstd-compressed chunks with
// message indexes, attachments and metadata in the data section; on Close the summary (schemas,
// channels, statistics, chunk, attachment and metadata indexes), summary offsets and the footer,
// all CRC-checked.
//
// Crash safety: the file grows in place. Every finished chunk and its message indexes go straight
// to the file (one writev), so a process killed at any instant (SIGKILL) leaves a file whose data
// section is valid up to its last complete chunk; McapReader recovers such a file by scanning.
// Schema and Channel records are written to the data section, outside chunks, before the first
// chunk that uses them, so a scan finds every channel without decompressing.
//
// Errors: every write is checked; the first failure (disk full, I/O error) is returned as a
// Status naming the file, the offset and the errno text, and every later call returns it again.
// Nothing aborts. Not thread-safe: one thread owns a writer.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "core/status.h"

namespace ttv {

struct McapWriterOptions {
  // Uncompressed bytes after which a chunk is compressed and written. A message larger than this
  // makes a chunk of its own.
  size_t chunk_size = 4 << 20;
  std::string compression = "zstd";  // "zstd" | "" (uncompressed chunks)
  int zstd_level = 1;                // zstd's levels: negative = faster, 1 fast, 19 small
  std::string profile;               // Header profile; "" = none (protobuf needs no profile)
  std::string library;               // Header library; empty: "ttvision <version>"
  // fdatasync after every so many bytes written (0: only at Close). Crash safety against a killed
  // process needs no sync (the kernel has the bytes); this bounds the loss on a power cut.
  uint64_t sync_bytes = 0;

  Status Check() const;
};

class McapWriter {
 public:
  // Creates (or truncates) `path` and writes the magic and the Header.
  static Result<std::unique_ptr<McapWriter>> Create(const std::string& path,
                                                    const McapWriterOptions& options);
  // Closes the file if Close was not called (errors are logged).
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // Registers a schema (encoding "protobuf": data is a serialized FileDescriptorSet and name the
  // full message name). Ids count from 1. Written to the file before its first channel's first
  // message, and in the summary.
  uint16_t AddSchema(std::string_view name, std::string_view encoding, std::string_view data);
  // Registers a channel; schema_id 0 = no schema. Ids count from 1.
  uint16_t AddChannel(std::string_view topic,
                      uint16_t schema_id,
                      std::string_view message_encoding,
                      const std::map<std::string, std::string>& metadata = {});

  // Appends one message to the current chunk (times in ns; MCAP timestamps are unsigned).
  Status Write(uint16_t channel,
               uint32_t sequence,
               uint64_t log_time,
               uint64_t publish_time,
               std::string_view data);
  // The same, the data given as pieces written back to back (no copy to join them first).
  Status Write(uint16_t channel,
               uint32_t sequence,
               uint64_t log_time,
               uint64_t publish_time,
               std::span<const std::string_view> data_parts);

  // An Attachment record (with CRC), written to the file at once; create_time = log_time.
  Status AddAttachment(std::string_view name,
                       std::string_view media_type,
                       uint64_t log_time,
                       std::string_view data);
  // A Metadata record, written to the file at once.
  Status AddMetadata(std::string_view name, const std::map<std::string, std::string>& metadata);

  // Compresses and writes the current chunk now (Close does it too).
  Status Flush();
  // Writes the last chunk, DataEnd, the summary and the footer, syncs and closes the file.
  // Calling it again returns the first call's result.
  Status Close();

  const std::string& path() const;
  // Bytes in the file so far (the current chunk, still in memory, not included).
  uint64_t bytes_written() const;
  uint64_t messages_written() const;
  // The first error, or OK.
  const Status& status() const;

 private:
  struct Impl;
  explicit McapWriter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttv
