// McapWriter and McapReader: round trips over many chunks, CRCs that catch any flipped byte,
// recovery of truncated and killed recordings, and write errors (unwritable path, full disk).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "core/test_temp_dir.h"
#include "record/crc32.h"
#include "record/mcap_reader.h"
#include "record/mcap_writer.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;


std::string TempPath(const std::string& name) {
  const fs::path dir = testing::ProcessTempDir("ttv_mcap_test");
  return (dir / name).string();
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void Spit(const std::string& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

struct Written {
  uint16_t channel;
  std::string topic;
  uint32_t sequence;
  uint64_t log_time;
  uint64_t publish_time;
  std::string data;
};

// The payload of message `i`: checkable from its sequence number alone.
std::string Payload(uint32_t i, size_t size) {
  std::string data(size, '\0');
  uint64_t x = i * 0x9E3779B97F4A7C15ull + 1;
  for (char& c : data) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    c = static_cast<char>(x);
  }
  return data;
}

struct Fixture {
  std::vector<Written> messages;
  std::map<std::string, std::string> attachments;
};

// Writes `count` messages on three channels (two schemas), times jittered so that chunks overlap
// in log time, plus two attachments and two metadata records.
Fixture WriteFile(const std::string& path,
                  const McapWriterOptions& options,
                  int count,
                  int max_size = 700,
                  size_t blob_size = 5000) {
  Fixture fixture;
  auto writer = McapWriter::Create(path, options);
  EXPECT_TRUE(writer.ok()) << writer.status().ToString();
  McapWriter& w = **writer;
  const uint16_t schema_a = w.AddSchema("test.A", "protobuf", std::string("\x0a\x01x", 3));
  const uint16_t schema_b = w.AddSchema("test.B", "jsonschema", "{}");
  const uint16_t channels[] = {w.AddChannel("/a", schema_a, "protobuf", {{"k", "v"}}),
                               w.AddChannel("/b", schema_b, "json"),
                               w.AddChannel("/raw", 0, "x-raw")};
  const char* topics[] = {"/a", "/b", "/raw"};
  EXPECT_TRUE(w.AddMetadata("first", {{"alpha", "1"}, {"beta", "two"}}).ok());
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<int> pick(0, 2);
  std::uniform_int_distribution<int> size(0, max_size);
  std::uniform_int_distribution<int> jitter(-30'000'000, 30'000'000);
  uint32_t sequences[3] = {0, 0, 0};
  for (int i = 0; i < count; ++i) {
    const int c = pick(rng);
    Written m;
    m.channel = channels[c];
    m.topic = topics[c];
    m.sequence = sequences[c]++;
    m.log_time = 1'700'000'000'000'000'000ull + uint64_t(i) * 1'000'000 + jitter(rng);
    m.publish_time = m.log_time - 5000;
    m.data = Payload(static_cast<uint32_t>(i), size(rng));
    EXPECT_TRUE(w.Write(m.channel, m.sequence, m.log_time, m.publish_time, m.data).ok());
    fixture.messages.push_back(std::move(m));
    if (i == count / 3) {
      fixture.attachments["rig.yaml"] = "%YAML:1.0\nframe_rate: 150\n";
      EXPECT_TRUE(
          w.AddAttachment("rig.yaml", "application/yaml", 42, "%YAML:1.0\nframe_rate: 150\n").ok());
    }
  }
  fixture.attachments["blob.bin"] = Payload(7, blob_size);
  EXPECT_TRUE(
      w.AddAttachment("blob.bin", "application/octet-stream", 43, Payload(7, blob_size)).ok());
  EXPECT_TRUE(w.AddMetadata("last", {{"gamma", ""}}).ok());
  const Status closed = w.Close();
  EXPECT_TRUE(closed.ok()) << closed.ToString();
  EXPECT_EQ(w.bytes_written(), fs::file_size(path));
  return fixture;
}

std::vector<Written> ReadAll(const McapReader& reader, McapReadOrder order, Status* status) {
  std::vector<Written> out;
  *status = reader.ForEachMessage(
      [&](const McapMessageView& m) {
        out.push_back({m.channel->id, m.topic(), m.sequence, m.log_time, m.publish_time,
                       std::string(m.data)});
        return true;
      },
      order);
  return out;
}

bool Same(const Written& a, const Written& b) {
  return a.channel == b.channel && a.topic == b.topic && a.sequence == b.sequence &&
         a.log_time == b.log_time && a.publish_time == b.publish_time && a.data == b.data;
}

TEST(Crc32, KnownValues) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(Crc32(""), 0u);
  // Running form over uneven pieces equals one pass (the 8-byte loop and the tail agree).
  const std::string data = Payload(3, 1000);
  uint32_t state = kCrc32Init;
  for (size_t at = 0, step = 1; at < data.size(); at += step, step = step * 2 % 29 + 1) {
    state = Crc32Update(state, data.data() + at, std::min(step, data.size() - at));
  }
  EXPECT_EQ(Crc32Final(state), Crc32(data));
}

class McapRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(McapRoundTrip, ManyMessagesOverManyChunks) {
  const std::string path = TempPath("roundtrip_" + GetParam() + ".mcap");
  McapWriterOptions options;
  options.chunk_size = 8 << 10;
  options.compression = GetParam();
  const Fixture fixture = WriteFile(path, options, 3000);

  auto reader = McapReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  const McapReader& r = **reader;
  EXPECT_TRUE(r.summary_used()) << r.note();
  EXPECT_FALSE(r.recovered());
  EXPECT_EQ(r.note(), "");
  EXPECT_EQ(r.library().rfind("ttvision ", 0), 0u) << r.library();
  EXPECT_TRUE(r.Verify().ok()) << r.Verify().ToString();

  ASSERT_EQ(r.schemas().size(), 2u);
  EXPECT_EQ(r.FindSchema(1)->name, "test.A");
  EXPECT_EQ(r.FindSchema(1)->data, std::string("\x0a\x01x", 3));
  EXPECT_EQ(r.FindSchema(2)->encoding, "jsonschema");
  ASSERT_EQ(r.channels().size(), 3u);
  EXPECT_EQ(r.FindChannel("/a")->metadata.at("k"), "v");
  EXPECT_EQ(r.FindChannel("/raw")->schema_id, 0);

  const McapStatistics& stats = r.statistics();
  EXPECT_EQ(stats.message_count, fixture.messages.size());
  EXPECT_EQ(stats.attachment_count, 2u);
  EXPECT_EQ(stats.metadata_count, 2u);
  EXPECT_GT(stats.chunk_count, 20u);
  EXPECT_EQ(stats.chunk_count, r.chunks().size());
  uint64_t start = UINT64_MAX, end = 0;
  std::map<std::string, uint64_t> per_topic;
  for (const Written& m : fixture.messages) {
    start = std::min(start, m.log_time);
    end = std::max(end, m.log_time);
    ++per_topic[m.topic];
  }
  EXPECT_EQ(stats.message_start_time, start);
  EXPECT_EQ(stats.message_end_time, end);
  for (const auto& [topic, count] : per_topic) EXPECT_EQ(r.MessageCount(topic), count) << topic;

  Status status;
  const std::vector<Written> in_file_order = ReadAll(r, McapReadOrder::kFile, &status);
  ASSERT_TRUE(status.ok()) << status.ToString();
  ASSERT_EQ(in_file_order.size(), fixture.messages.size());
  for (size_t i = 0; i < in_file_order.size(); ++i) {
    ASSERT_TRUE(Same(in_file_order[i], fixture.messages[i])) << "message " << i;
  }
  const std::vector<Written> by_time = ReadAll(r, McapReadOrder::kLogTime, &status);
  ASSERT_TRUE(status.ok()) << status.ToString();
  std::vector<Written> expected = fixture.messages;
  std::stable_sort(expected.begin(), expected.end(),
                   [](const Written& a, const Written& b) { return a.log_time < b.log_time; });
  ASSERT_EQ(by_time.size(), expected.size());
  for (size_t i = 0; i < by_time.size(); ++i) {
    ASSERT_EQ(by_time[i].log_time, expected[i].log_time) << i;
  }
  // Chunks overlap in time, so the merge really had to interleave them.
  bool overlap = false;
  const std::vector<McapChunkInfo> chunks = r.chunks();
  for (size_t i = 1; i < chunks.size(); ++i) {
    overlap |= chunks[i].message_start_time < chunks[i - 1].message_end_time;
  }
  EXPECT_TRUE(overlap);

  ASSERT_EQ(r.attachments().size(), 2u);
  for (const McapAttachmentInfo& info : r.attachments()) {
    const Result<std::string> data = r.ReadAttachment(info);
    ASSERT_TRUE(data.ok()) << data.status().ToString();
    EXPECT_EQ(*data, fixture.attachments.at(info.name));
    EXPECT_EQ(info.data_size, data->size());
  }
  EXPECT_EQ(r.FindAttachment("rig.yaml")->media_type, "application/yaml");
  EXPECT_EQ(r.FindAttachment("rig.yaml")->log_time, 42u);
  ASSERT_EQ(r.metadata().size(), 2u);
  EXPECT_EQ(r.FindMetadata("first")->metadata.at("beta"), "two");
  EXPECT_EQ(r.FindMetadata("last")->metadata.at("gamma"), "");

  // Stopping early is not an error.
  int seen = 0;
  EXPECT_TRUE(r.ForEachMessage([&](const McapMessageView&) { return ++seen < 10; }).ok());
  EXPECT_EQ(seen, 10);
}

INSTANTIATE_TEST_SUITE_P(Compression,
                         McapRoundTrip,
                         ::testing::Values("zstd", ""),
                         [](const ::testing::TestParamInfo<std::string>& param) {
                           return std::string(param.param.empty() ? "none" : "zstd");
                         });

TEST(McapWriter, EmptyFileAndBigMessages) {
  const std::string path = TempPath("empty.mcap");
  {
    auto writer = McapWriter::Create(path, {});
    ASSERT_TRUE(writer.ok());
    ASSERT_TRUE((*writer)->Close().ok());
    EXPECT_TRUE((*writer)->Close().ok());  // again: the same result
    EXPECT_FALSE((*writer)->Write(1, 0, 0, 0, "x").ok());
  }
  auto reader = McapReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_TRUE((*reader)->summary_used());
  EXPECT_EQ((*reader)->statistics().message_count, 0u);
  EXPECT_TRUE((*reader)->Verify().ok());

  // Messages far larger than the chunk size, written as pieces.
  McapWriterOptions options;
  options.chunk_size = 4096;
  auto writer = McapWriter::Create(path, options);
  ASSERT_TRUE(writer.ok());
  const uint16_t channel = (*writer)->AddChannel("/big", 0, "x-raw");
  const std::string big = Payload(1, 3 << 20);
  const std::string_view parts[] = {std::string_view(big).substr(0, 100),
                                    std::string_view(big).substr(100)};
  ASSERT_TRUE((*writer)->Write(channel, 0, 1, 1, parts).ok());
  ASSERT_TRUE((*writer)->Write(channel, 1, 2, 2, big).ok());
  EXPECT_FALSE((*writer)->Write(9, 0, 0, 0, "no such channel").ok());
  ASSERT_TRUE((*writer)->Close().ok());
  reader = McapReader::Open(path);
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->chunks().size(), 2u);
  int count = 0;
  ASSERT_TRUE((*reader)
                  ->ForEachMessage([&](const McapMessageView& m) {
                    EXPECT_EQ(m.data, big);
                    return ++count > 0;
                  })
                  .ok());
  EXPECT_EQ(count, 2);
}

TEST(McapWriter, OptionsAreChecked) {
  McapWriterOptions options;
  options.compression = "lz4";
  EXPECT_EQ(options.Check().field(), "compression");
  options = {};
  options.chunk_size = 10;
  EXPECT_EQ(options.Check().field(), "chunk_size");
  options = {};
  options.zstd_level = 99;
  EXPECT_EQ(options.Check().field(), "zstd_level");
  EXPECT_FALSE(McapWriter::Create(TempPath("x.mcap"), options).ok());
}

// Every single flipped byte anywhere in a file is caught: Open fails, or Verify does.
TEST(McapReader, EveryFlippedByteIsDetected) {
  const std::string path = TempPath("flip_source.mcap");
  McapWriterOptions options;
  options.chunk_size = 1024;
  WriteFile(path, options, 40, 100, 200);
  const std::string bytes = Slurp(path);
  ASSERT_GT(bytes.size(), 3000u);
  const std::string flipped = TempPath("flipped.mcap");
  Spit(flipped, bytes);
  std::fstream file(flipped, std::ios::in | std::ios::out | std::ios::binary);
  auto put = [&](size_t at, char c) {
    file.seekp(static_cast<std::streamoff>(at));
    file.put(c);
    file.flush();
  };
  int undetected = 0;
  for (size_t at = 0; at < bytes.size(); ++at) {
    put(at, static_cast<char>(bytes[at] ^ 0x10));
    auto reader = McapReader::Open(flipped);
    const Status verified = reader.ok() ? (*reader)->Verify() : reader.status();
    put(at, bytes[at]);
    if (!reader.ok()) continue;
    if (verified.ok()) {
      ++undetected;
      ADD_FAILURE() << "flip at offset " << at << " of " << bytes.size() << " went unnoticed";
      if (undetected > 5) break;
    } else {
      EXPECT_NE(verified.message().find(flipped), std::string::npos) << verified.message();
    }
  }
}

TEST(McapReader, CorruptChunkSummaryAndAttachmentAreReported) {
  const std::string path = TempPath("corrupt_source.mcap");
  McapWriterOptions options;
  options.chunk_size = 4096;
  const Fixture fixture = WriteFile(path, options, 500);
  const std::string bytes = Slurp(path);
  auto reader = McapReader::Open(path);
  ASSERT_TRUE(reader.ok());
  const std::vector<McapChunkInfo> chunks = (*reader)->chunks();
  const McapAttachmentInfo blob = *(*reader)->FindAttachment("blob.bin");
  const std::string copy_path = TempPath("corrupt.mcap");

  {  // A byte inside the third chunk's compressed records: reading its messages fails there.
    std::string copy = bytes;
    const McapChunkInfo& chunk = chunks[2];
    copy[chunk.offset + chunk.length - 20] ^= 0x01;
    Spit(copy_path, copy);
    auto r = McapReader::Open(copy_path);
    ASSERT_TRUE(r.ok());
    EXPECT_TRUE((*r)->summary_used());
    Status status;
    const std::vector<Written> read = ReadAll(**r, McapReadOrder::kFile, &status);
    ASSERT_FALSE(status.ok());
    EXPECT_NE(status.message().find(copy_path), std::string::npos);
    EXPECT_NE(status.message().find("offset " + std::to_string(chunk.offset)), std::string::npos)
        << status.message();
    EXPECT_LT(read.size(), fixture.messages.size());
  }
  {  // A byte of an attachment's data: its CRC says so.
    std::string copy = bytes;
    copy[blob.offset + blob.length - 100] ^= 0x01;
    Spit(copy_path, copy);
    auto r = McapReader::Open(copy_path);
    ASSERT_TRUE(r.ok());
    const Result<std::string> data = (*r)->ReadAttachment(*(*r)->FindAttachment("blob.bin"));
    ASSERT_FALSE(data.ok());
    EXPECT_NE(data.status().message().find("CRC mismatch"), std::string::npos);
    EXPECT_TRUE((*r)->ReadAttachment(*(*r)->FindAttachment("rig.yaml")).ok());
  }
  {  // A byte of the summary: the summary is not trusted, the file is scanned instead and still
     // reads completely.
    std::string copy = bytes;
    copy[bytes.size() - 100] ^= 0x01;
    Spit(copy_path, copy);
    auto r = McapReader::Open(copy_path);
    ASSERT_TRUE(r.ok());
    EXPECT_FALSE((*r)->summary_used());
    EXPECT_FALSE((*r)->recovered());
    EXPECT_NE((*r)->note().find("summary CRC mismatch"), std::string::npos) << (*r)->note();
    EXPECT_FALSE((*r)->Verify().ok());
    Status status;
    const std::vector<Written> read = ReadAll(**r, McapReadOrder::kFile, &status);
    EXPECT_TRUE(status.ok()) << status.ToString();
    EXPECT_EQ(read.size(), fixture.messages.size());
    EXPECT_EQ((*r)->statistics().message_count, fixture.messages.size());
    EXPECT_EQ((*r)->attachments().size(), 2u);
    EXPECT_EQ((*r)->metadata().size(), 2u);
  }
}

TEST(McapReader, RejectsWhatIsNotMcap) {
  const std::string path = TempPath("not.mcap");
  Spit(path, "hello, this is not an MCAP file at all");
  auto reader = McapReader::Open(path);
  ASSERT_FALSE(reader.ok());
  EXPECT_NE(reader.status().message().find("not an MCAP file"), std::string::npos);
  EXPECT_NE(reader.status().message().find(path), std::string::npos);
  reader = McapReader::Open(TempPath("missing.mcap"));
  ASSERT_FALSE(reader.ok());
  EXPECT_EQ(reader.status().code(), StatusCode::kNotFound);
  EXPECT_FALSE(McapReader::Open(fs::temp_directory_path().string()).ok());
}

// A file cut anywhere (a writer killed mid-write) is read up to its last complete chunk.
TEST(McapReader, RecoversTruncatedFilesUpToTheLastCompleteChunk) {
  const std::string path = TempPath("truncate_source.mcap");
  McapWriterOptions options;
  options.chunk_size = 2048;
  const Fixture fixture = WriteFile(path, options, 800);
  const std::string bytes = Slurp(path);
  auto full = McapReader::Open(path);
  ASSERT_TRUE(full.ok());
  const std::vector<McapChunkInfo> chunks = (*full)->chunks();
  ASSERT_GT(chunks.size(), 30u);
  // Messages per chunk, in file order.
  std::vector<size_t> chunk_messages(chunks.size(), 0);
  {
    size_t index = 0;
    ASSERT_TRUE((*full)
                    ->ForEachMessage(
                        [&](const McapMessageView& m) {
                          while (chunks[index].offset != m.chunk_offset) ++index;
                          ++chunk_messages[index];
                          return true;
                        },
                        McapReadOrder::kFile)
                    .ok());
  }
  const size_t header_end = chunks.front().offset;  // magic, header, schemas... then chunk 0
  std::mt19937_64 rng(5);
  std::vector<size_t> cuts;
  for (int i = 0; i < 150; ++i)
    cuts.push_back(std::uniform_int_distribution<size_t>(0, bytes.size() - 1)(rng));
  for (const McapChunkInfo& chunk :
       {chunks[0], chunks[1], chunks[chunks.size() / 2], chunks.back()}) {
    for (const int d : {-1, 0, 1, 9, 30}) {
      cuts.push_back(std::clamp<size_t>(chunk.offset + d, 0, bytes.size() - 1));
      cuts.push_back(std::clamp<size_t>(chunk.offset + chunk.length + d, 0, bytes.size() - 1));
    }
  }
  for (size_t cut = 0; cut < 40; ++cut) cuts.push_back(cut);
  const std::string cut_path = TempPath("truncated.mcap");
  for (const size_t cut : cuts) {
    Spit(cut_path, std::string_view(bytes).substr(0, cut));
    auto reader = McapReader::Open(cut_path);
    if (cut < 8 + 9 + 4) {
      EXPECT_FALSE(reader.ok()) << cut;
      continue;
    }
    if (!reader.ok()) {
      // Only a file cut inside its Header record may be refused.
      EXPECT_LT(cut, header_end) << reader.status().ToString();
      continue;
    }
    const McapReader& r = **reader;
    EXPECT_TRUE(r.recovered()) << cut;
    EXPECT_FALSE(r.summary_used());
    EXPECT_FALSE(r.note().empty());
    EXPECT_FALSE(r.Verify().ok());
    size_t expected = 0;
    for (size_t i = 0; i < chunks.size(); ++i) {
      if (chunks[i].offset + chunks[i].length <= cut) expected += chunk_messages[i];
    }
    Status status;
    const std::vector<Written> read = ReadAll(r, McapReadOrder::kFile, &status);
    ASSERT_TRUE(status.ok()) << "cut at " << cut << ": " << status.ToString();
    ASSERT_EQ(read.size(), expected) << "cut at " << cut << ": " << r.note();
    for (size_t i = 0; i < read.size(); ++i) ASSERT_TRUE(Same(read[i], fixture.messages[i])) << i;
    EXPECT_EQ(r.statistics().message_count, expected) << cut;
    EXPECT_EQ(ReadAll(r, McapReadOrder::kLogTime, &status).size(), expected);
    // The channels are known from the data section, whatever chunk was cut.
    if (expected > 0) {
      EXPECT_GE(r.channels().size(), 1u);
    }
    // The attachment written a third of the way in is there once the cut is past it.
    const McapAttachmentInfo* rig = (*full)->FindAttachment("rig.yaml");
    EXPECT_EQ(r.FindAttachment("rig.yaml") != nullptr, rig->offset + rig->length <= cut) << cut;
  }
}

// A writer process killed with SIGKILL while writing leaves a file readable up to its last chunk.
TEST(McapReader, RecoversTheFileOfAKilledWriter) {
  const std::string path = TempPath("killed.mcap");
  fs::remove(path);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    McapWriterOptions options;
    options.chunk_size = 16 << 10;
    auto writer = McapWriter::Create(path, options);
    if (!writer.ok()) ::_exit(3);
    const uint16_t channel = (*writer)->AddChannel("/counter", 0, "x-raw");
    for (uint32_t i = 0;; ++i) {
      if (!(*writer)->Write(channel, i, i, i, Payload(i, 100 + i % 300)).ok()) ::_exit(4);
    }
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    std::error_code error;
    if (fs::file_size(path, error) > (2u << 20) && !error) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(::kill(child, SIGKILL), 0);
  int wstatus = 0;
  ASSERT_EQ(::waitpid(child, &wstatus, 0), child);
  ASSERT_TRUE(WIFSIGNALED(wstatus)) << "the writer exited by itself: " << wstatus;

  auto reader = McapReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_TRUE((*reader)->recovered());
  uint32_t next = 0;
  const Status status = (*reader)->ForEachMessage(
      [&](const McapMessageView& m) {
        EXPECT_EQ(m.sequence, next);
        EXPECT_EQ(m.data, Payload(next, 100 + next % 300));
        ++next;
        return true;
      },
      McapReadOrder::kFile);
  EXPECT_TRUE(status.ok()) << status.ToString();
  EXPECT_GT(next, 5000u);  // 2 MiB of ~250-byte messages
  EXPECT_EQ((*reader)->statistics().message_count, next);
}

TEST(McapWriter, UnwritablePathIsAStatus) {
  const std::string path = "/nonexistent-ttv-dir/recording.mcap";
  auto writer = McapWriter::Create(path, {});
  ASSERT_FALSE(writer.ok());
  EXPECT_NE(writer.status().message().find(path), std::string::npos);
  EXPECT_NE(writer.status().message().find("No such file or directory"), std::string::npos)
      << writer.status().message();
}

TEST(McapWriter, FullDeviceIsAStatus) {
  // /dev/full: every write fails with ENOSPC, as on a full disk.
  auto writer = McapWriter::Create("/dev/full", {});
  ASSERT_FALSE(writer.ok());
  EXPECT_NE(writer.status().message().find("/dev/full"), std::string::npos);
  EXPECT_NE(writer.status().message().find("No space left on device"), std::string::npos)
      << writer.status().message();
}

// Runs `body` with the process's file size limit at `limit` bytes (writes past it fail with
// EFBIG, like a disk filling up mid-recording), then restores it.
void WithFileSizeLimit(rlim_t limit, const std::function<void()>& body) {
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = ::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = limit;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  body();
  ::setrlimit(RLIMIT_FSIZE, &old);
  ::signal(SIGXFSZ, old_handler);
}

TEST(McapWriter, DiskFullMidRecordingFailsCleanlyAndLeavesARecoverableFile) {
  const std::string path = TempPath("full.mcap");
  Status first_error;
  uint32_t written = 0;
  WithFileSizeLimit(300 << 10, [&] {
    McapWriterOptions options;
    options.chunk_size = 8 << 10;
    auto writer = McapWriter::Create(path, options);
    ASSERT_TRUE(writer.ok());
    const uint16_t channel = (*writer)->AddChannel("/counter", 0, "x-raw");
    for (uint32_t i = 0; i < 100000; ++i) {
      const Status status = (*writer)->Write(channel, i, i, i, Payload(i, 200));
      if (!status.ok()) {
        first_error = status;
        break;
      }
      ++written;
    }
    ASSERT_FALSE(first_error.ok());
    EXPECT_EQ((*writer)->Write(channel, 0, 0, 0, "more").message(), first_error.message());
    EXPECT_EQ((*writer)->Close().message(), first_error.message());
  });
  EXPECT_NE(first_error.message().find(path), std::string::npos);
  EXPECT_NE(first_error.message().find("File too large"), std::string::npos)
      << first_error.message();
  auto reader = McapReader::Open(path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_TRUE((*reader)->recovered());
  const uint64_t recovered = (*reader)->statistics().message_count;
  EXPECT_GT(recovered, 1000u);
  EXPECT_LE(recovered, written);
  uint32_t next = 0;
  EXPECT_TRUE((*reader)
                  ->ForEachMessage([&](const McapMessageView& m) {
                    EXPECT_EQ(m.data, Payload(next++, 200));
                    return true;
                  })
                  .ok());
  EXPECT_EQ(next, recovered);
}

}  // namespace
}  // namespace ttv
