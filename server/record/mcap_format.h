// The MCAP container's binary layout (mcap.dev/spec, major version 0), shared by McapWriter and
// McapReader: opcodes, the magic, and little-endian field encoding and decoding. Internal to
// server/record.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <string_view>

namespace ttv::mcap {

static_assert(std::endian::native == std::endian::little, "MCAP fields are little-endian");

enum Opcode : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

inline constexpr std::string_view kMagic{"\x89MCAP0\r\n", 8};
inline constexpr size_t kRecordPrefix = 1 + 8;                   // opcode, content length
inline constexpr size_t kFooterRecordSize = kRecordPrefix + 20;  // two offsets and a CRC
inline constexpr size_t kDataEndRecordSize = kRecordPrefix + 4;
// Message record content before its data: channel_id, sequence, log_time, publish_time.
inline constexpr size_t kMessageHeaderSize = 2 + 4 + 8 + 8;

// --- Encoding into a growing buffer ---
template <typename T>
inline void Put(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out->append(bytes, sizeof(T));
}
inline void PutU8(std::string* out, uint8_t v) { out->push_back(static_cast<char>(v)); }
inline void PutU16(std::string* out, uint16_t v) { Put(out, v); }
inline void PutU32(std::string* out, uint32_t v) { Put(out, v); }
inline void PutU64(std::string* out, uint64_t v) { Put(out, v); }
inline void PutString(std::string* out, std::string_view s) {
  PutU32(out, static_cast<uint32_t>(s.size()));
  out->append(s);
}
inline void PutStringMap(std::string* out, const std::map<std::string, std::string>& map) {
  uint64_t bytes = 0;
  for (const auto& [key, value] : map) bytes += 8 + key.size() + value.size();
  PutU32(out, static_cast<uint32_t>(bytes));
  for (const auto& [key, value] : map) {
    PutString(out, key);
    PutString(out, value);
  }
}
// Starts a record; returns the position of its length field for EndRecord.
inline size_t BeginRecord(std::string* out, Opcode opcode) {
  PutU8(out, opcode);
  const size_t at = out->size();
  PutU64(out, 0);
  return at;
}
inline void EndRecord(std::string* out, size_t length_at) {
  const uint64_t length = out->size() - length_at - 8;
  std::memcpy(out->data() + length_at, &length, 8);
}

// --- Decoding: a bounds-checked cursor over one record's content ---
class FieldReader {
 public:
  explicit FieldReader(std::string_view bytes) : bytes_(bytes) {}

  bool ok() const { return ok_; }
  size_t position() const { return at_; }
  size_t remaining() const { return ok_ ? bytes_.size() - at_ : 0; }
  std::string_view rest() const { return ok_ ? bytes_.substr(at_) : std::string_view(); }

  template <typename T>
  T Get() {
    T value{};
    if (!Need(sizeof(T))) return value;
    std::memcpy(&value, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return value;
  }
  uint8_t U8() { return Get<uint8_t>(); }
  uint16_t U16() { return Get<uint16_t>(); }
  uint32_t U32() { return Get<uint32_t>(); }
  uint64_t U64() { return Get<uint64_t>(); }
  std::string_view Bytes(uint64_t size) {
    if (!Need(size)) return {};
    const std::string_view out = bytes_.substr(at_, size);
    at_ += size;
    return out;
  }
  std::string String() { return std::string(Bytes(U32())); }
  std::map<std::string, std::string> StringMap() {
    std::map<std::string, std::string> map;
    FieldReader entries(Bytes(U32()));
    while (ok_ && entries.ok() && entries.remaining() > 0) {
      std::string key = entries.String();
      std::string value = entries.String();
      if (entries.ok()) map[std::move(key)] = std::move(value);
    }
    if (!entries.ok()) ok_ = false;
    return map;
  }

 private:
  bool Need(uint64_t size) {
    if (!ok_ || size > bytes_.size() - at_) {
      ok_ = false;
      return false;
    }
    return true;
  }

  std::string_view bytes_;
  size_t at_ = 0;
  bool ok_ = true;
};

}  // namespace ttv::mcap
