// The Recorder: topics, schemas, log and publish times, lossless frames, the bounded queue and a
// disk that fills up.
#include "core/test_temp_dir.h"
#include "record/recorder.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <array>
#include <filesystem>
#include <opencv2/core.hpp>
#include <random>
#include <thread>

#include "core/test_rigs.h"
#include "core/time.h"
#include "record/mcap_reader.h"
#include "ttvision/v1/camera.pb.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;

using ttvision::v1::Envelope;

std::string TempDir(const std::string& name) {
  const fs::path dir = testing::ProcessTempDir("ttv_recorder_test") / name;
  fs::remove_all(dir);
  return dir.string();
}

Rig TestRig(int width = 64, int height = 48) {
  std::mt19937_64 rng(3);
  Rig rig;
  rig.frame_rate = 150.0;
  const PixelFormat formats[] = {PixelFormat::kBgr8, PixelFormat::kMono8, PixelFormat::kBayerRg8};
  const CameraRole roles[] = {CameraRole::kBoth, CameraRole::kBall, CameraRole::kRacket};
  for (int i = 0; i < 3; ++i) {
    RigCamera camera;
    camera.model = testing::RandomCamera(rng, "cam" + std::to_string(i));
    camera.model.image_width = width;
    camera.model.image_height = height;
    camera.pixel_format = formats[i];
    camera.role = roles[i];
    rig.cameras.push_back(camera);
  }
  return rig;
}

std::shared_ptr<const Envelope> Ball(uint64_t timestamp_ns, double x) {
  auto envelope = std::make_shared<Envelope>();
  envelope->set_publish_time_ns(timestamp_ns + 1000);
  auto* ball = envelope->mutable_ball();
  ball->set_frame(timestamp_ns / 1000);
  ball->set_timestamp_ns(timestamp_ns);
  ball->mutable_position()->set_x(x);
  ball->mutable_position()->set_y(-0.25);
  ball->mutable_position()->set_z(0.3);
  ball->set_measured(true);
  return envelope;
}

std::shared_ptr<const Envelope> Preview(const std::string& camera, uint64_t timestamp_ns) {
  auto envelope = std::make_shared<Envelope>();
  auto* image = envelope->mutable_image();
  image->set_camera(camera);
  image->set_timestamp_ns(timestamp_ns);
  image->set_encoding(ttvision::v1::IMAGE_ENCODING_JPEG);
  image->set_data(std::string(1000, 'j'));
  return envelope;
}

struct Read {
  std::string topic;
  std::string schema;
  uint64_t log_time;
  uint64_t publish_time;
  std::string data;
};

std::vector<Read> ReadMessages(const McapReader& reader) {
  std::vector<Read> out;
  const Status status = reader.ForEachMessage(
      [&](const McapMessageView& m) {
        out.push_back({m.topic(), std::string(m.schema_name()), m.log_time, m.publish_time,
                       std::string(m.data)});
        return true;
      },
      McapReadOrder::kFile);
  EXPECT_TRUE(status.ok()) << status.ToString();
  return out;
}

TEST(Recorder, StreamMessagesLandOnTheirTopicsWithLogAndPublishTimes) {
  const std::string dir = TempDir("stream");
  const Rig rig = TestRig();
  RecordingRequest request;
  request.foxglove = false;  // our channels alone here; Foxglove's below
  auto recorder = Recorder::Start(dir, "rec-1", request, rig);
  ASSERT_TRUE(recorder.ok()) << recorder.status().ToString();
  EXPECT_EQ((*recorder)->path(), dir + "/rec-1.mcap");

  std::vector<std::shared_ptr<const Envelope>> sent;
  const uint64_t before = static_cast<uint64_t>(NowRealtimeNs());
  for (int i = 0; i < 200; ++i) {
    sent.push_back(Ball(1'000'000'000ull + i * 6'666'667ull, 0.01 * i));
    (*recorder)->Write(sent.back());
  }
  auto observations = std::make_shared<Envelope>();
  observations->mutable_observations()->set_camera("cam1");
  observations->mutable_observations()->set_timestamp_ns(77);
  observations->mutable_observations()->add_balls()->set_radius_px(4.5);
  (*recorder)->Write(observations);
  auto stroke = std::make_shared<Envelope>();
  stroke->mutable_stroke()->set_timestamp_ns(88);
  stroke->mutable_stroke()->set_type(ttvision::v1::STROKE_TYPE_TOP_SPIN);
  (*recorder)->Write(stroke);
  auto status = std::make_shared<Envelope>();  // no timestamp: publish time = envelope's
  status->set_publish_time_ns(99);
  status->mutable_recording()->set_id("x");
  (*recorder)->Write(status);
  (*recorder)->Write(Preview("cam0", 5));            // images: none -> not recorded
  (*recorder)->Write(std::make_shared<Envelope>());  // no payload -> nothing
  (*recorder)->Write(nullptr);
  ASSERT_TRUE((*recorder)->Stop().ok());
  const uint64_t after = static_cast<uint64_t>(NowRealtimeNs());
  const RecorderStats stats = (*recorder)->stats();
  EXPECT_EQ(stats.state, RecorderState::kStopped);
  EXPECT_EQ(stats.messages, 203u);
  EXPECT_EQ(stats.images, 0u);
  EXPECT_EQ(stats.bytes, fs::file_size(stats.path));
  EXPECT_GE(stats.stop_ns, stats.start_ns);
  (*recorder)->Write(Ball(1, 1));  // after Stop: ignored
  EXPECT_TRUE((*recorder)->Stop().ok());

  auto reader = McapReader::Open(stats.path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_TRUE((*reader)->summary_used());
  EXPECT_TRUE((*reader)->Verify().ok());
  const std::vector<Read> read = ReadMessages(**reader);
  ASSERT_EQ(read.size(), 203u);
  uint64_t last_log = 0;
  for (int i = 0; i < 200; ++i) {
    EXPECT_EQ(read[i].topic, "/ball");
    EXPECT_EQ(read[i].schema, "ttvision.v1.BallState");
    EXPECT_EQ(read[i].publish_time, sent[i]->ball().timestamp_ns());
    EXPECT_GE(read[i].log_time, before);
    EXPECT_LE(read[i].log_time, after);
    EXPECT_GE(read[i].log_time, last_log);
    last_log = read[i].log_time;
    EXPECT_EQ(read[i].data, sent[i]->ball().SerializeAsString());  // the payload, not the Envelope
  }
  EXPECT_EQ(read[200].topic, "/cam1/observations");
  EXPECT_EQ(read[200].schema, "ttvision.v1.CameraObservations");
  EXPECT_EQ(read[200].publish_time, 77u);
  EXPECT_EQ(read[201].topic, "/stroke");
  EXPECT_EQ(read[201].publish_time, 88u);
  EXPECT_EQ(read[202].topic, "/recording");
  EXPECT_EQ(read[202].publish_time, 99u);
  EXPECT_EQ((*reader)->MessageCount("/ball"), 200u);

  // Schemas carry a FileDescriptorSet from which the message decodes (the Foxglove convention).
  const McapChannel* channel = (*reader)->FindChannel("/ball");
  ASSERT_NE(channel, nullptr);
  EXPECT_EQ(channel->message_encoding, "protobuf");
  const McapSchema* schema = (*reader)->FindSchema(channel->schema_id);
  ASSERT_NE(schema, nullptr);
  EXPECT_EQ(schema->encoding, "protobuf");
  google::protobuf::FileDescriptorSet set;
  ASSERT_TRUE(set.ParseFromString(schema->data));
  google::protobuf::DescriptorPool pool;
  for (const auto& file : set.file()) ASSERT_NE(pool.BuildFile(file), nullptr) << file.name();
  const google::protobuf::Descriptor* descriptor = pool.FindMessageTypeByName(schema->name);
  ASSERT_NE(descriptor, nullptr);
  google::protobuf::DynamicMessageFactory factory(&pool);
  std::unique_ptr<google::protobuf::Message> decoded(factory.GetPrototype(descriptor)->New());
  ASSERT_TRUE(decoded->ParseFromString(read[7].data));
  EXPECT_EQ(decoded->ShortDebugString(), sent[7]->ball().ShortDebugString());

  // The rig and the recording's facts.
  const McapAttachmentInfo* rig_yaml = (*reader)->FindAttachment("rig.yaml");
  ASSERT_NE(rig_yaml, nullptr);
  const Result<std::string> text = (*reader)->ReadAttachment(*rig_yaml);
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(*text, FormatRig(rig));
  const McapMetadata* metadata = (*reader)->FindMetadata("recording");
  ASSERT_NE(metadata, nullptr);
  EXPECT_EQ(metadata->metadata.at("id"), "rec-1");
  EXPECT_EQ(metadata->metadata.at("cameras"), "cam0,cam1,cam2");
  EXPECT_EQ(metadata->metadata.at("roles"), "both,ball,racket");
  EXPECT_EQ(metadata->metadata.at("pixel_formats"), "bgr8,mono8,bayer_rg8");
  EXPECT_EQ(metadata->metadata.at("frame_rate"), "150");
  EXPECT_EQ(metadata->metadata.at("images_mode"), "none");
  EXPECT_FALSE(metadata->metadata.at("server_version").empty());
  const McapMetadata* end = (*reader)->FindMetadata("recording_end");
  ASSERT_NE(end, nullptr);
  EXPECT_EQ(end->metadata.at("messages"), "203");

  ttvision::v1::RecordingStatus proto;
  FillRecordingStatus(stats, &proto);
  EXPECT_EQ(proto.id(), "rec-1");
  EXPECT_EQ(proto.state(), ttvision::v1::RECORDING_STATE_STOPPED);
  EXPECT_EQ(proto.bytes(), stats.bytes);
  EXPECT_EQ(proto.messages(), 203u);
  EXPECT_EQ(proto.images_mode(), "none");
}

// Foxglove's channels beside ours (on by default): the scene from each ball message, the rig's
// table, /tf and calibrations at the start and about once a second, previews as CompressedImage;
// every schema builds its message from its FileDescriptorSet alone.
TEST(Recorder, FoxgloveChannelsBesideOurs) {
  const std::string dir = TempDir("foxglove");
  RecordingRequest request;
  request.images = RecordImages::kPreview;
  auto recorder = Recorder::Start(dir, "fox", request, TestRig());
  ASSERT_TRUE(recorder.ok()) << recorder.status().ToString();
  for (int i = 0; i < 50; ++i) (*recorder)->Write(Ball(1'000'000'000ull + i * 6'666'667ull, 0.01 * i));
  (*recorder)->Write(Preview("cam1", 1'000'000'000ull));
  ASSERT_TRUE((*recorder)->Stop().ok());
  auto reader = McapReader::Open((*recorder)->path());
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->MessageCount("/ball"), 50u);
  EXPECT_EQ((*reader)->MessageCount("/foxglove/scene"), 50u + 1u);  // each ball, and the table
  EXPECT_GE((*reader)->MessageCount("/tf"), 1u);
  for (const char* camera : {"cam0", "cam1", "cam2"}) {
    EXPECT_GE((*reader)->MessageCount(std::string("/") + camera + "/calibration"), 1u) << camera;
  }
  EXPECT_EQ((*reader)->MessageCount("/cam1/image"), 1u);
  EXPECT_EQ((*reader)->MessageCount("/cam1/image/compressed"), 1u);
  for (const auto& [topic, schema_name] : std::vector<std::pair<std::string, std::string>>{
           {"/foxglove/scene", "foxglove.SceneUpdate"}, {"/tf", "foxglove.FrameTransforms"},
           {"/cam2/calibration", "foxglove.CameraCalibration"}, {"/cam1/image/compressed", "foxglove.CompressedImage"}}) {
    SCOPED_TRACE(topic);
    const McapChannel* channel = (*reader)->FindChannel(topic);
    ASSERT_NE(channel, nullptr);
    const McapSchema* schema = (*reader)->FindSchema(channel->schema_id);
    ASSERT_NE(schema, nullptr);
    EXPECT_EQ(schema->name, schema_name);
    google::protobuf::FileDescriptorSet set;
    ASSERT_TRUE(set.ParseFromString(schema->data));
    google::protobuf::DescriptorPool pool;
    for (const auto& file : set.file()) ASSERT_NE(pool.BuildFile(file), nullptr) << file.name();
    EXPECT_NE(pool.FindMessageTypeByName(schema_name), nullptr);
  }
  EXPECT_EQ((*reader)->FindMetadata("recording")->metadata.at("foxglove"), "true");

  // Asked not to: ours alone.
  request.foxglove = false;
  auto plain = Recorder::Start(dir, "plain", request, TestRig());
  ASSERT_TRUE(plain.ok());
  (*plain)->Write(Ball(1'000'000'000ull, 0.0));
  ASSERT_TRUE((*plain)->Stop().ok());
  auto plain_reader = McapReader::Open((*plain)->path());
  ASSERT_TRUE(plain_reader.ok());
  EXPECT_EQ((*plain_reader)->FindChannel("/foxglove/scene"), nullptr);
  EXPECT_EQ((*plain_reader)->FindChannel("/tf"), nullptr);
}

TEST(Recorder, PreviewImagesOfTheChosenCamerasAtTheirRate) {
  const std::string dir = TempDir("preview");
  RecordingRequest request;
  request.images = RecordImages::kPreview;  // 5 Hz by default
  request.cameras = {"cam0", "cam2"};
  auto recorder = Recorder::Start(dir, "preview", request, TestRig());
  ASSERT_TRUE(recorder.ok()) << recorder.status().ToString();
  const uint64_t t0 = 1'000'000'000'000ull;
  for (int i = 0; i < 300; ++i) {  // 2 s at 150 fps, with 1 ms of jitter
    const uint64_t t = t0 + i * 6'666'667ull + (i % 3) * 1'000'000ull;
    for (const char* camera : {"cam0", "cam1", "cam2"}) (*recorder)->Write(Preview(camera, t));
    (*recorder)->WriteFrameSet(i, {}, {int64_t(t), int64_t(t), int64_t(t)}, int64_t(t));
  }
  ASSERT_TRUE((*recorder)->Stop().ok());
  const RecorderStats stats = (*recorder)->stats();
  EXPECT_EQ(stats.images, 20u);
  EXPECT_EQ(stats.images_dropped, 0u);
  EXPECT_EQ(stats.cameras, (std::vector<std::string>{"cam0", "cam2"}));
  auto reader = McapReader::Open(stats.path);
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->MessageCount("/cam0/image"), 10u);
  EXPECT_EQ((*reader)->MessageCount("/cam1/image"), 0u);
  EXPECT_EQ((*reader)->MessageCount("/cam2/image"), 10u);
  EXPECT_EQ((*reader)->MessageCount("/frame_sets"), 300u);
  EXPECT_EQ((*reader)->FindMetadata("recording")->metadata.at("image_rate_hz"), "5");
}

TEST(Recorder, LosslessImagesAreRawAndExact) {
  const std::string dir = TempDir("lossless");
  const Rig rig = TestRig();
  RecordingRequest request;
  request.images = RecordImages::kLossless;
  request.foxglove = false;  // every message read below is ours
  auto recorder = Recorder::Start(dir, "lossless", request, rig);
  ASSERT_TRUE(recorder.ok()) << recorder.status().ToString();
  cv::RNG rng(9);
  std::vector<std::vector<cv::Mat>> sent;
  for (int f = 0; f < 12; ++f) {
    std::vector<cv::Mat> images = {cv::Mat(48, 64, CV_8UC3), cv::Mat(48, 64, CV_8UC1),
                                   cv::Mat(48, 64, CV_8UC1)};
    for (cv::Mat& image : images) rng.fill(image, cv::RNG::UNIFORM, 0, 256);
    // A region of a larger image: not continuous, rows are packed on the way out.
    cv::Mat big(100, 100, CV_8UC3);
    rng.fill(big, cv::RNG::UNIFORM, 0, 256);
    if (f == 3) images[0] = big(cv::Rect(5, 7, 64, 48));
    if (f == 4) images[1] = cv::Mat();  // cam1 had no image
    std::vector<int64_t> stamps = {1000 + f, 2000 + f, 3000 + f};
    if (f == 4) stamps[1] = -1;
    (*recorder)->WriteFrameSet(100 + f, images, stamps, 5000 + f);
    sent.push_back(images);
  }
  ASSERT_TRUE((*recorder)->Stop().ok());
  EXPECT_EQ((*recorder)->stats().images, 35u);
  auto reader = McapReader::Open((*recorder)->path());
  ASSERT_TRUE(reader.ok());
  int images = 0, sets = 0;
  ASSERT_TRUE((*reader)
                  ->ForEachMessage([&](const McapMessageView& m) {
                    if (m.topic() == "/frame_sets") {
                      ttvision::v1::FrameSetRecord record;
                      EXPECT_TRUE(record.ParseFromString(std::string(m.data)));
                      EXPECT_EQ(record.frame(), 100u + sets);
                      EXPECT_EQ(record.cameras_size(), 3);
                      EXPECT_EQ(record.timestamps_ns(1), sets == 4 ? -1 : 2000 + sets);
                      EXPECT_EQ(m.publish_time, 5000u + sets);
                      ++sets;
                      return true;
                    }
                    ttvision::v1::CameraImage image;
                    EXPECT_TRUE(image.ParseFromString(std::string(m.data)));
                    EXPECT_EQ(m.schema_name(), "ttvision.v1.CameraImage");
                    EXPECT_EQ(image.encoding(), ttvision::v1::IMAGE_ENCODING_RAW);
                    EXPECT_EQ("/" + image.camera() + "/image", m.topic());
                    const int camera = image.camera().back() - '0';
                    const int f = static_cast<int>(image.frame()) - 100;
                    EXPECT_EQ(f, sets);  // images come before their frame set's record
                    EXPECT_EQ(image.pixel_format(),
                              (std::array<std::string, 3>{"bgr8", "mono8", "bayer_rg8"})[camera]);
                    EXPECT_EQ(m.publish_time, uint64_t(1000 * (camera + 1) + f));
                    const cv::Mat& original = sent[f][camera];
                    const cv::Mat packed = original.clone();
                    EXPECT_EQ(image.data(), std::string(reinterpret_cast<const char*>(packed.data),
                                                        packed.total() * packed.elemSize()));
                    EXPECT_EQ(image.width(), 64u);
                    EXPECT_EQ(image.height(), 48u);
                    ++images;
                    return true;
                  })
                  .ok());
  EXPECT_EQ(images, 35);
  EXPECT_EQ(sets, 12);
}

TEST(Recorder, LosslessRateAndChosenCameras) {
  const std::string dir = TempDir("lossless_rate");
  RecordingRequest request;
  request.images = RecordImages::kLossless;
  request.cameras = {"cam1"};
  request.image_rate_hz = 10.0;
  auto recorder = Recorder::Start(dir, "rate", request, TestRig());
  ASSERT_TRUE(recorder.ok());
  const std::vector<cv::Mat> images = {cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(1)),
                                       cv::Mat(48, 64, CV_8UC1, cv::Scalar::all(2)),
                                       cv::Mat(48, 64, CV_8UC1, cv::Scalar::all(3))};
  for (int i = 0; i < 150; ++i) {  // 1 s at 150 fps
    const int64_t t = 1'000'000'000 + i * 6'666'667;
    (*recorder)->WriteFrameSet(i, images, {t, t, t}, t);
  }
  ASSERT_TRUE((*recorder)->Stop().ok());
  auto reader = McapReader::Open((*recorder)->path());
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->MessageCount("/cam0/image"), 0u);
  EXPECT_EQ((*reader)->MessageCount("/cam1/image"), 10u);
  EXPECT_EQ((*reader)->MessageCount("/frame_sets"), 150u);
}

TEST(Recorder, ATooSmallQueueDropsImagesAndSaysSo) {
  const std::string dir = TempDir("small_queue");
  RecordingRequest request;
  request.images = RecordImages::kLossless;
  // 1280x1024 bgr8 frames (3.9 MB) into a 1 MiB queue: none fits.
  auto recorder = Recorder::Start(dir, "small", request, TestRig(1280, 1024), {}, 1 << 20);
  ASSERT_TRUE(recorder.ok());
  const std::vector<cv::Mat> images = {cv::Mat(1024, 1280, CV_8UC3, cv::Scalar::all(1)), cv::Mat(),
                                       cv::Mat()};
  for (int i = 0; i < 20; ++i) (*recorder)->WriteFrameSet(i, images, {i, -1, -1}, i + 1);
  RecorderStats stats = (*recorder)->stats();
  EXPECT_EQ(stats.state, RecorderState::kRecording);
  EXPECT_EQ(stats.images_dropped, 20u);
  EXPECT_NE(stats.message.find("cannot keep up"), std::string::npos) << stats.message;
  ASSERT_TRUE((*recorder)->Stop().ok());  // dropping images is not a failure
  stats = (*recorder)->stats();
  EXPECT_EQ(stats.images, 0u);
  EXPECT_EQ(stats.messages, 20u + 5u);  // the frame-set records, the rig's Foxglove messages
  const Result<RecorderStats> on_disk = ReadRecordingStats(stats.path);
  ASSERT_TRUE(on_disk.ok()) << on_disk.status().ToString();
  EXPECT_EQ(on_disk->id, "small");
  EXPECT_EQ(on_disk->state, RecorderState::kStopped);
  EXPECT_EQ(on_disk->start_ns, stats.start_ns);
  EXPECT_GE(on_disk->stop_ns, stats.start_ns);
  EXPECT_EQ(on_disk->bytes, stats.bytes);
  EXPECT_EQ(on_disk->messages, 20u + 5u);  // the table, /tf, 3 calibrations
  EXPECT_EQ(on_disk->images_dropped, 20u);
  EXPECT_EQ(on_disk->images_mode, RecordImages::kLossless);
  EXPECT_EQ(on_disk->cameras, (std::vector<std::string>{"cam0", "cam1", "cam2"}));
  ttvision::v1::RecordingStatus proto;
  FillRecordingStatus(stats, &proto);
  EXPECT_EQ(proto.images_dropped(), 20u);
  EXPECT_EQ(proto.images_mode(), "lossless");
  EXPECT_NE(proto.message().find("cannot keep up"), std::string::npos);
  auto reader = McapReader::Open(stats.path);
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ((*reader)->MessageCount("/frame_sets"), 20u);
  EXPECT_EQ((*reader)->FindMetadata("recording_end")->metadata.at("images_dropped"), "20");
}

TEST(Recorder, ADiskThatFillsUpFailsTheRecordingNotTheProcess) {
  const std::string dir = TempDir("disk_full");
  RecordingRequest request;
  request.images = RecordImages::kLossless;
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = ::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 2 << 20;  // writes past 2 MiB fail with EFBIG
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  McapWriterOptions options;
  options.chunk_size = 256 << 10;
  options.compression = "";  // incompressible on purpose
  auto recorder = Recorder::Start(dir, "full", request, TestRig(320, 240), options);
  ASSERT_TRUE(recorder.ok()) << recorder.status().ToString();
  cv::Mat image(240, 320, CV_8UC3);
  cv::randu(image, 0, 256);
  for (int i = 0; i < 100; ++i) {
    (*recorder)->WriteFrameSet(i, {image, cv::Mat(), cv::Mat()}, {i, -1, -1}, i);
    (*recorder)->Write(Ball(i + 1, 0.0));
  }
  const Status stopped = (*recorder)->Stop();
  ::setrlimit(RLIMIT_FSIZE, &old);
  ::signal(SIGXFSZ, old_handler);
  ASSERT_FALSE(stopped.ok());
  const RecorderStats stats = (*recorder)->stats();
  EXPECT_EQ(stats.state, RecorderState::kFailed);
  EXPECT_NE(stats.message.find(stats.path), std::string::npos) << stats.message;
  EXPECT_NE(stats.message.find("File too large"), std::string::npos) << stats.message;
  EXPECT_EQ(stopped.message(), stats.message);
  EXPECT_LT(stats.images, 100u);
  (*recorder)->Write(Ball(1, 0.0));  // ignored
  ttvision::v1::RecordingStatus proto;
  FillRecordingStatus(stats, &proto);
  EXPECT_EQ(proto.state(), ttvision::v1::RECORDING_STATE_FAILED);
  // What reached the disk is readable.
  auto reader = McapReader::Open(stats.path);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  EXPECT_TRUE((*reader)->recovered());
  EXPECT_GE((*reader)->MessageCount("/cam0/image"), 4u);
  const Result<RecorderStats> on_disk = ReadRecordingStats(stats.path);
  ASSERT_TRUE(on_disk.ok());
  EXPECT_EQ(on_disk->state, RecorderState::kRecovered);
  EXPECT_NE(on_disk->message.find("not closed"), std::string::npos);
  EXPECT_EQ(on_disk->images, (*reader)->MessageCount("/cam0/image"));
  EXPECT_NE((*reader)->FindAttachment("rig.yaml"), nullptr);
}

TEST(Recorder, BadRequestsAreRefused) {
  const std::string dir = TempDir("bad");
  const Rig rig = TestRig();
  EXPECT_EQ(Recorder::Start(dir, "../escape", {}, rig).status().field(), "id");
  EXPECT_EQ(Recorder::Start(dir, "", {}, rig).status().field(), "id");
  RecordingRequest request;
  request.cameras = {"cam7"};
  const auto unknown = Recorder::Start(dir, "x", request, rig);
  EXPECT_EQ(unknown.status().field(), "cameras");
  EXPECT_NE(unknown.status().message().find("cam7"), std::string::npos);
  request = {};
  request.image_rate_hz = -1;
  EXPECT_EQ(Recorder::Start(dir, "x", request, rig).status().field(), "image_rate_hz");
  {
    auto first = Recorder::Start(dir, "twice", {}, rig);
    ASSERT_TRUE(first.ok());
  }
  const auto second = Recorder::Start(dir, "twice", {}, rig);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.status().message().find("exists"), std::string::npos);
  RecordImages images;
  EXPECT_TRUE(ParseRecordImages("lossless", &images));
  EXPECT_EQ(images, RecordImages::kLossless);
  EXPECT_FALSE(ParseRecordImages("raw", &images));
}

TEST(Recorder, WriteRateIsMeasured) {
  const std::string dir = TempDir("rate");
  RecordingRequest request;
  request.images = RecordImages::kLossless;
  McapWriterOptions options;
  options.chunk_size = 64 << 10;
  auto recorder = Recorder::Start(dir, "rate", request, TestRig(320, 240), options);
  ASSERT_TRUE(recorder.ok());
  cv::Mat image(240, 320, CV_8UC3);
  cv::randu(image, 0, 256);
  const int64_t end = NowMonotonicNs() + 1'300'000'000;
  for (int i = 0; NowMonotonicNs() < end; ++i) {
    (*recorder)->WriteFrameSet(i, {image, cv::Mat(), cv::Mat()}, {i, -1, -1}, i);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const RecorderStats stats = (*recorder)->stats();
  // About 100 frames of 230 kB a second; a floor far below that.
  EXPECT_GT(stats.write_rate_bps, 1e6) << stats.bytes;
  ASSERT_TRUE((*recorder)->Stop().ok());
  EXPECT_EQ((*recorder)->stats().write_rate_bps, 0.0);
}

}  // namespace
}  // namespace ttv
