#include "capture/aravis_source.h"

#ifndef TTV_ARAVIS_ENABLED

namespace ttv {

Result<std::unique_ptr<FrameSource>> CreateAravisSource(const SourceOptions&) {
  return Status(StatusCode::kFailedPrecondition,
                "this ttvision was built without Aravis (ARAVIS_ENABLED=OFF): no aravis source");
}

}  // namespace ttv

#else  // TTV_ARAVIS_ENABLED

#include <arpa/inet.h>
#include <arv.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "capture/clock_mapper.h"
#include "capture/frame_set_assembler.h"
#include "core/time.h"

namespace ttv {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kPollNs = 100 * kMs;          // longest stream wait: stop, controls, checks
constexpr int64_t kRetryNs = 1000 * kMs;        // an absent or lost camera is retried this often
constexpr int64_t kErrorRetryNs = 5000 * kMs;   // a camera that rejected a setting
constexpr int64_t kProbeTimeoutNs = 200 * kMs;  // GVCP discovery answer
constexpr int64_t kControlWaitNs = 3000 * kMs;  // SetControl waits this long for the camera
constexpr size_t kImagePool = 8;                // per camera, recycled once the reader let go
constexpr int64_t kMaxArrivalAgeNs = 500 * 1'000'000;  // a frame's first packet, at most this long ago
constexpr size_t kMaxReadySets = 4;             // frame sets waiting for Read; older are dropped

// Aravis' device list and its interface objects are process-wide and not thread-safe: device
// enumeration and opening are serialised across cameras.
std::mutex& AravisMutex() {
  static std::mutex mutex;
  return mutex;
}

std::string TakeError(GError** error) {
  if (*error == nullptr) return {};
  std::string message = (*error)->message != nullptr ? (*error)->message : "unknown error";
  g_clear_error(error);
  return message;
}

// A GError of the camera's link (timeouts, lost control, busy) rather than of the value asked.
bool IsLinkError(const GError* error) {
  if (error == nullptr || error->domain != arv_device_error_quark()) return false;
  switch (error->code) {
    case ARV_DEVICE_ERROR_NOT_CONNECTED:
    case ARV_DEVICE_ERROR_TRANSFER_ERROR:
    case ARV_DEVICE_ERROR_TIMEOUT:
    case ARV_DEVICE_ERROR_NOT_CONTROLLER:
    case ARV_DEVICE_ERROR_PROTOCOL_ERROR_ACCESS_DENIED:
    case ARV_DEVICE_ERROR_PROTOCOL_ERROR_BUSY:
      return true;
    default:
      return false;
  }
}

// The status of a setting that failed with `error` (consumed): the camera rejects the value
// (kInvalidArgument naming `field`), or its link failed (kUnavailable: retried later).
Status SettingFailed(const char* field, const std::string& what, GError** error) {
  const bool link = IsLinkError(*error);
  const std::string message = StrCat(what, ": ", TakeError(error));
  if (link) return Status(StatusCode::kUnavailable, StrCat(field, ": ", message));
  return Status::BadField(field, message);
}

bool ParseIpv4(const std::string& text, in_addr* address) {
  return inet_pton(AF_INET, text.c_str(), address) == 1;
}

// Sends a GigE Vision discovery command to address:3956 and waits for the acknowledge. True if a
// device answers within `timeout_ns` (a unicast discovery: any GigE Vision device answers it,
// whoever controls it).
bool ProbeGigE(const in_addr& address, int64_t timeout_ns) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(3956);
  to.sin_addr = address;
  static std::atomic<uint16_t> request_id{1};
  const uint16_t id = static_cast<uint16_t>(request_id.fetch_add(1) | 0x8000);
  // GVCP header: key 0x42, flags (ack required, broadcast ack allowed), DISCOVERY_CMD 0x0002,
  // length 0, request id.
  const uint8_t command[8] = {0x42,
                              0x11,
                              0x00,
                              0x02,
                              0x00,
                              0x00,
                              static_cast<uint8_t>(id >> 8),
                              static_cast<uint8_t>(id & 0xff)};
  bool answered = false;
  if (::sendto(fd, command, sizeof(command), 0, reinterpret_cast<const sockaddr*>(&to),
               sizeof(to)) == sizeof(command)) {
    const int64_t deadline = NowMonotonicNs() + timeout_ns;
    for (;;) {
      const int64_t left = deadline - NowMonotonicNs();
      if (left <= 0) break;
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>((left + kMs - 1) / kMs)) <= 0) break;
      uint8_t ack[600];
      const ssize_t n = ::recv(fd, ack, sizeof(ack), 0);
      // Acknowledge header: status, DISCOVERY_ACK 0x0003, length, ack id.
      if (n >= 8 && ack[2] == 0x00 && ack[3] == 0x03 && ack[6] == command[6] &&
          ack[7] == command[7]) {
        answered = true;
        break;
      }
    }
  }
  ::close(fd);
  return answered;
}

// Aravis' automatic socket buffer is too small for whole frames arriving at once: on loopback at
// 1280x1024 Mono8 and 150 Hz it lost ~80 % of the frames, and none with a 4 MB buffer. (Run with
// CAP_NET_RAW, Aravis reads a packet socket's ring instead, which needs no socket buffer.)
void SizeSocketBuffer(ArvStream* stream, size_t payload) {
  const size_t wanted = std::clamp<size_t>(4 * payload, 4u << 20, 64u << 20);
  g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED, "socket-buffer-size",
               static_cast<gint>(wanted), nullptr);
  static std::once_flag warned;
  size_t limit = 0;
  if (FILE* f = std::fopen("/proc/sys/net/core/rmem_max", "r")) {
    unsigned long long value = 0;
    if (std::fscanf(f, "%llu", &value) == 1) limit = static_cast<size_t>(value);
    std::fclose(f);
  }
  if (::geteuid() != 0 && limit > 0 && limit < 2 * payload) {
    std::call_once(warned, [&] {
      TTV_LOG(WARNING) << "aravis: net.core.rmem_max is " << limit << " bytes: GigE frames of "
                       << payload
                       << " bytes may be lost; raise it (sysctl -w net.core.rmem_max=" << wanted
                       << ") or run with CAP_NET_RAW";
    });
  }
}

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

// The camera's entries of an enumeration feature (empty when it lacks the feature).
std::vector<std::string> Entries(ArvCamera* camera, const char* feature) {
  std::vector<std::string> out;
  GError* error = nullptr;
  guint n = 0;
  const char** entries =
      arv_camera_dup_available_enumerations_as_strings(camera, feature, &n, &error);
  g_clear_error(&error);
  if (entries != nullptr) {
    for (guint i = 0; i < n; ++i) out.emplace_back(entries[i]);
    g_free(entries);
  }
  return out;
}

bool Has(const std::vector<std::string>& items, const std::string& item) {
  return std::find(items.begin(), items.end(), item) != items.end();
}

bool FeatureAvailable(ArvCamera* camera, const char* feature) {
  GError* error = nullptr;
  const bool available = arv_camera_is_feature_available(camera, feature, &error);
  g_clear_error(&error);
  return available;
}

// Forward distance between two frame ids: GigE Vision 1.x block ids are 16-bit and skip 0
// (65535 is followed by 1); 0 when the ids do not follow (a restarted camera).
uint64_t FrameIdStep(uint64_t last, uint64_t id) {
  uint64_t step = 0;
  if (id > last) {
    step = id - last;
  } else if (last <= 0xffff && id <= 0xffff) {
    step = id + 0xffff - last;
  }
  return step <= 10'000 ? step : 0;
}

// Copies (or converts) an Aravis image into the rig camera's image type: CV_8UC1 for mono8 and
// bayer_rg8, CV_8UC3 BGR for bgr8. False, with the reason, for a format that does not fit.
bool ToRigImage(const uint8_t* data,
                int width,
                int height,
                size_t stride,
                ArvPixelFormat format,
                PixelFormat rig_format,
                cv::Mat* out,
                std::string* why) {
  const bool color =
      format == ARV_PIXEL_FORMAT_RGB_8_PACKED || format == ARV_PIXEL_FORMAT_BGR_8_PACKED;
  const bool mono = format == ARV_PIXEL_FORMAT_MONO_8;
  const bool bayer = format == ARV_PIXEL_FORMAT_BAYER_RG_8;
  if (!color && !mono && !bayer) {
    *why = StrCat("pixel format 0x", std::hex, static_cast<uint32_t>(format),
                  " is not Mono8, BayerRG8, RGB8 or BGR8");
    return false;
  }
  const cv::Mat in(height, width, color ? CV_8UC3 : CV_8UC1, const_cast<uint8_t*>(data), stride);
  switch (rig_format) {
    case PixelFormat::kMono8:
      if (mono) {
        in.copyTo(*out);
      } else if (color) {
        cv::cvtColor(
            in, *out,
            format == ARV_PIXEL_FORMAT_RGB_8_PACKED ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
      } else {
        *why = "a mono8 rig camera cannot use BayerRG8 (set pixel_format bayer_rg8 in rig.yaml)";
        return false;
      }
      return true;
    case PixelFormat::kBayerRg8:
      if (!bayer) {
        *why = "a bayer_rg8 rig camera needs BayerRG8 images";
        return false;
      }
      in.copyTo(*out);
      return true;
    case PixelFormat::kBgr8:
      if (format == ARV_PIXEL_FORMAT_BGR_8_PACKED) {
        in.copyTo(*out);
      } else if (format == ARV_PIXEL_FORMAT_RGB_8_PACKED) {
        cv::cvtColor(in, *out, cv::COLOR_RGB2BGR);
      } else if (mono) {
        cv::cvtColor(in, *out, cv::COLOR_GRAY2BGR);
      } else {
        cv::cvtColor(in, *out, cv::COLOR_BayerBG2BGR);  // GenICam BayerRG8 is OpenCV's BayerBG
      }
      return true;
  }
  return false;
}

// The GenICam pixel format a rig camera asks for when the options name none, best first.
std::vector<std::string> PreferredFormats(PixelFormat rig_format) {
  switch (rig_format) {
    case PixelFormat::kMono8:
      return {"Mono8"};
    case PixelFormat::kBayerRg8:
      return {"BayerRG8"};
    case PixelFormat::kBgr8:
      return {"BGR8", "RGB8", "BGR8Packed", "RGB8Packed"};
  }
  return {};
}

enum class Trigger { kFree, kSoftware, kLine0 };

class AravisSource;

// One camera: its connection, settings, stream and health, all in its own thread.
class CameraWorker {
 public:
  CameraWorker(AravisSource* source,
               size_t rig_index,
               const AravisCameraOptions& options,
               const RigCamera& rig_camera,
               double frame_rate);
  ~CameraWorker() { Stop(); }

  void Start() {
    thread_ = std::thread([this] { Run(); });
  }
  void Stop();
  // Waits until the first connection attempt is over (or `timeout_ns`); its status.
  Status WaitFirstAttempt(int64_t timeout_ns);
  CameraHealth Health() const;
  Status SetControl(const CameraControl& control);
  const std::string& name() const { return options_.name; }
  size_t rig_index() const { return rig_index_; }

 private:
  struct Connection {
    ArvCamera* camera = nullptr;
    ArvStream* stream = nullptr;
    gulong lost_handler = 0;
    std::string label;  // "cam0 (127.0.0.1, Aravis Fake SIM0)"
    std::optional<in_addr> gige_address;
  };

  void Run();
  Status Connect(Connection* connection);
  Status Configure(Connection* connection);
  // Streams until stopped, lost or the images do not fit; returns the state to show then.
  CameraState Stream(Connection* connection, std::string* message);
  void Release(Connection* connection, bool alive);
  bool HandleBuffer(ArvBuffer* buffer, std::string* error);
  void ApplyPendingControl(Connection* connection);
  Status ApplyExposure(ArvCamera* camera, double exposure_s);
  Status ApplyGain(ArvCamera* camera, double gain_db);
  void ReadBack(ArvCamera* camera);
  cv::Mat* PoolImage(int rows, int cols, int type);
  void SetState(CameraState state, std::string message);
  bool SleepFor(int64_t ns);  // false when stopping
  static void OnControlLost(ArvDevice*, gpointer self);

  AravisSource* source_;
  const size_t rig_index_;
  AravisCameraOptions options_;  // exposure_s and gain_db follow SetControl
  const RigCamera rig_camera_;
  const double frame_rate_;
  const int64_t period_ns_;
  const int64_t stall_ns_;
  const int64_t lost_ns_;
  Trigger trigger_ = Trigger::kFree;

  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> control_lost_{false};
  std::mutex wake_mutex_;
  std::condition_variable wake_;

  // Camera-thread state.
  ClockMapper clock_;
  std::optional<uint64_t> last_frame_id_;
  std::vector<cv::Mat> pool_;
  double exposure_s_ = 0.0;  // as read back from the camera (the rig's when it has none)
  double gain_db_ = 0.0;
  bool auto_exposure_ = false;

  // Shared with Health, SetControl and WaitFirstAttempt.
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  CameraHealth health_;
  int64_t last_frame_mono_ns_ = 0;
  std::deque<int64_t> recent_mono_ns_;  // successful frames of the last second
  bool first_attempt_done_ = false;
  Status first_attempt_;
  bool connected_ = false;
  std::optional<CameraControl> pending_control_;
  uint64_t control_serial_ = 0, control_done_ = 0;
  Status control_status_;
};

class AravisSource final : public FrameSource {
 public:
  static Result<std::unique_ptr<FrameSource>> Create(const SourceOptions& options);
  ~AravisSource() override { Stop(); }

  SourceType type() const override { return SourceType::kAravis; }
  Rig rig() const override { return rig_; }
  Next Read(int64_t timeout_ns, SourceFrameSet* out) override;
  std::vector<CameraHealth> Health() const override;
  bool live() const override { return true; }
  Status SetControl(const std::string& camera, const CameraControl& control) override;
  void Stop() override;

  // From the camera threads.
  void OnFrame(size_t rig_index, int64_t timestamp_ns, cv::Mat image);
  void OnLost(size_t rig_index);
  // Releases a lost camera's objects in the background (a dead GigE camera's release waits for
  // its GVCP timeouts, ~2.5 s): the camera thread goes on to probing at once.
  void Reap(ArvCamera* camera, ArvStream* stream);

 private:
  AravisSource() = default;
  void PollLocked(int64_t now_ns);
  void ReaperLoop();

  Rig rig_;
  std::vector<std::unique_ptr<CameraWorker>> workers_;

  mutable std::mutex mutex_;
  std::condition_variable ready_cv_;
  std::unique_ptr<FrameSetAssembler> assembler_;
  struct Ready {
    AssembledSet set;
    int64_t complete_ns = 0;
  };
  std::deque<Ready> ready_;
  std::vector<uint64_t> dropped_sets_;  // per rig camera: its frames in sets dropped unread
  uint64_t sequence_ = 0;
  bool stopped_ = false;

  std::mutex reap_mutex_;
  std::condition_variable reap_cv_;
  std::vector<std::pair<ArvCamera*, ArvStream*>> reap_;
  bool reap_stop_ = false;
  std::thread reaper_;
};

// ---------------------------------------------------------------------------------------------
// CameraWorker

CameraWorker::CameraWorker(AravisSource* source,
                           size_t rig_index,
                           const AravisCameraOptions& options,
                           const RigCamera& rig_camera,
                           double frame_rate)
    : source_(source),
      rig_index_(rig_index),
      options_(options),
      rig_camera_(rig_camera),
      frame_rate_(frame_rate),
      period_ns_(SecondsToNanos(1.0 / frame_rate)),
      stall_ns_(std::max<int64_t>(3 * SecondsToNanos(1.0 / frame_rate), 500 * kMs)),
      lost_ns_(std::max<int64_t>(5 * SecondsToNanos(1.0 / frame_rate), 1000 * kMs)) {
  trigger_ = options.trigger == "software" ? Trigger::kSoftware
             : options.trigger == "line0"  ? Trigger::kLine0
                                           : Trigger::kFree;
  exposure_s_ = options.exposure_s > 0.0 ? options.exposure_s : rig_camera.exposure_s;
  health_.name = options.name;
  health_.state = CameraState::kStarting;
  health_.exposure_s = exposure_s_;
  health_.gain_db = std::max(0.0, options.gain_db);
}

void CameraWorker::Stop() {
  stop_ = true;
  { std::lock_guard<std::mutex> lock(wake_mutex_); }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool CameraWorker::SleepFor(int64_t ns) {
  std::unique_lock<std::mutex> lock(wake_mutex_);
  wake_.wait_for(lock, std::chrono::nanoseconds(ns), [this] { return stop_.load(); });
  return !stop_;
}

void CameraWorker::SetState(CameraState state, std::string message) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (health_.state != state || health_.message != message) {
    if (state == CameraState::kDisconnected || state == CameraState::kError) {
      TTV_LOG(WARNING) << "aravis: camera " << options_.name << ": " << CameraStateName(state)
                       << ": " << message;
    }
  }
  health_.state = state;
  health_.message = std::move(message);
  if (state != CameraState::kStreaming && state != CameraState::kStarting) {
    recent_mono_ns_.clear();
  }
}

Status CameraWorker::WaitFirstAttempt(int64_t timeout_ns) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait_for(lock, std::chrono::nanoseconds(timeout_ns),
                    [this] { return first_attempt_done_; });
  return first_attempt_done_ ? first_attempt_ : Status::Ok();
}

CameraHealth CameraWorker::Health() const {
  std::lock_guard<std::mutex> lock(mutex_);
  CameraHealth health = health_;
  const int64_t now = NowMonotonicNs();
  size_t recent = 0;
  for (const int64_t t : recent_mono_ns_) recent += t >= now - kNanosPerSecond;
  health.fps = static_cast<double>(recent);
  if ((health.state == CameraState::kStreaming || health.state == CameraState::kStarting) &&
      connected_ && now - last_frame_mono_ns_ > stall_ns_) {
    health.message = StrCat(
        health.state == CameraState::kStarting ? "connected; no frame yet for " : "no frame for ",
        (now - last_frame_mono_ns_) / kMs, " ms",
        trigger_ == Trigger::kLine0 ? " (is the Line0 trigger running?)" : "");
    health.state = CameraState::kStalled;
  }
  return health;
}

Status CameraWorker::SetControl(const CameraControl& control) {
  if (control.exposure_s && !(*control.exposure_s > 0.0 && *control.exposure_s <= 1.0)) {
    return Status::BadField("exposure_s", StrCat("must be in (0, 1] s, got ", *control.exposure_s));
  }
  if (control.gain_db && !(*control.gain_db >= 0.0)) {
    return Status::BadField("gain_db", StrCat("must be >= 0, got ", *control.gain_db));
  }
  std::unique_lock<std::mutex> lock(mutex_);
  // Kept for reconnections too.
  if (control.exposure_s) options_.exposure_s = *control.exposure_s;
  if (control.gain_db) options_.gain_db = *control.gain_db;
  if (!connected_) {
    return Status(StatusCode::kUnavailable,
                  StrCat("camera ", options_.name, " is ", CameraStateName(health_.state),
                         "; the setting applies when it connects"));
  }
  CameraControl merged = pending_control_.value_or(CameraControl{});
  if (control.exposure_s) merged.exposure_s = control.exposure_s;
  if (control.gain_db) merged.gain_db = control.gain_db;
  pending_control_ = merged;
  const uint64_t serial = ++control_serial_;
  if (!changed_.wait_for(lock, std::chrono::nanoseconds(kControlWaitNs),
                         [&] { return control_done_ >= serial || !connected_; })) {
    return Status(StatusCode::kUnavailable,
                  StrCat("camera ", options_.name, " did not answer in time"));
  }
  if (control_done_ < serial) {
    return Status(
        StatusCode::kUnavailable,
        StrCat("camera ", options_.name, " was lost; the setting applies when it reconnects"));
  }
  return control_status_;
}

void CameraWorker::OnControlLost(ArvDevice*, gpointer self) {
  static_cast<CameraWorker*>(self)->control_lost_ = true;
}

void CameraWorker::Run() {
  while (!stop_) {
    Connection connection;
    const Status status = Connect(&connection);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!first_attempt_done_) {
        first_attempt_done_ = true;
        first_attempt_ = status.code() == StatusCode::kInvalidArgument ? status : Status::Ok();
      }
      connected_ = status.ok();
    }
    changed_.notify_all();
    if (!status.ok()) {
      const bool rejected = status.code() == StatusCode::kInvalidArgument;
      SetState(rejected ? CameraState::kError : CameraState::kDisconnected,
               status.field().empty() ? status.message()
                                      : StrCat(status.field(), ": ", status.message()));
      if (!SleepFor(rejected ? kErrorRetryNs : kRetryNs)) break;
      continue;
    }
    std::string message;
    const CameraState end = Stream(&connection, &message);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      connected_ = false;
    }
    changed_.notify_all();
    source_->OnLost(rig_index_);
    if (stop_) break;
    SetState(end, message);
    if (!SleepFor(end == CameraState::kError ? kErrorRetryNs : kRetryNs / 4)) break;
  }
}

Status CameraWorker::Connect(Connection* c) {
  control_lost_ = false;
  last_frame_id_.reset();
  clock_.Reset();
  GError* error = nullptr;
  std::string id;  // what arv_camera_new opens
  if (!options_.address.empty()) {
    in_addr address{};
    if (ParseIpv4(options_.address, &address)) {
      if (!ProbeGigE(address, kProbeTimeoutNs)) {
        return Status(StatusCode::kUnavailable,
                      StrCat("no GigE Vision camera answers at ", options_.address));
      }
      c->gige_address = address;
    }
    id = options_.address;
  } else {
    std::lock_guard<std::mutex> lock(AravisMutex());
    arv_update_device_list();
    const unsigned n = arv_get_n_devices();
    std::vector<std::string> seen;
    for (unsigned i = 0; i < n; ++i) {
      const char* device_id = arv_get_device_id(i);
      const char* serial = arv_get_device_serial_nbr(i);
      const char* address = arv_get_device_address(i);
      if (device_id == nullptr) continue;
      seen.push_back(device_id);
      if ((!options_.serial.empty() && serial != nullptr && options_.serial == serial) ||
          (!options_.device_id.empty() && options_.device_id == device_id)) {
        id = device_id;
        in_addr ip{};
        if (address != nullptr && ParseIpv4(address, &ip)) c->gige_address = ip;
      }
    }
    if (id.empty()) {
      return Status(StatusCode::kUnavailable,
                    StrCat("no camera with ",
                           options_.serial.empty() ? "device id " + options_.device_id
                                                   : "serial " + options_.serial,
                           seen.empty() ? " (no cameras found)" : " (found: " + Join(seen) + ")"));
    }
  }
  {
    std::lock_guard<std::mutex> lock(AravisMutex());
    c->camera = arv_camera_new(id.c_str(), &error);
  }
  if (c->camera == nullptr) {
    return Status(StatusCode::kUnavailable, StrCat("cannot open ", id, ": ", TakeError(&error)));
  }
  if (arv_camera_is_gv_device(c->camera) &&
      !arv_gv_device_is_controller(ARV_GV_DEVICE(arv_camera_get_device(c->camera)))) {
    Release(c, false);  // not ours to stop; its release waits for GVCP timeouts
    return Status(StatusCode::kUnavailable, StrCat("another application controls the camera at ",
                                                   id, " (GigE Vision control channel taken)"));
  }
  // Out-of-range values fail with an error instead of being written as they are (Aravis' default
  // is not to check).
  arv_camera_set_range_check_policy(c->camera, ARV_RANGE_CHECK_POLICY_ENABLE);
  const char* vendor = arv_camera_get_vendor_name(c->camera, nullptr);
  const char* model = arv_camera_get_model_name(c->camera, nullptr);
  const char* serial = arv_camera_get_device_serial_number(c->camera, nullptr);
  c->label = StrCat(options_.name, " (", id, ": ", vendor ? vendor : "?", " ", model ? model : "?",
                    " ", serial ? serial : "?", ")");
  Status status = Configure(c);
  if (status.ok()) {
    c->stream = arv_camera_create_stream(c->camera, nullptr, nullptr, &error);
    if (c->stream == nullptr) {
      status =
          Status(StatusCode::kUnavailable, StrCat("cannot create its stream: ", TakeError(&error)));
    }
  }
  if (status.ok()) {
    const guint payload = arv_camera_get_payload(c->camera, &error);
    if (error != nullptr || payload == 0) {
      status = Status(StatusCode::kUnavailable, StrCat("no payload size: ", TakeError(&error)));
    } else {
      for (int i = 0; i < options_.buffers; ++i) {
        arv_stream_push_buffer(c->stream, arv_buffer_new_allocate(payload));
      }
      if (ARV_IS_GV_STREAM(c->stream)) SizeSocketBuffer(c->stream, payload);
    }
  }
  if (status.ok()) {
    c->lost_handler = g_signal_connect(arv_camera_get_device(c->camera), "control-lost",
                                       G_CALLBACK(&CameraWorker::OnControlLost), this);
    arv_camera_start_acquisition(c->camera, &error);
    if (error != nullptr) {
      status =
          Status(StatusCode::kUnavailable, StrCat("cannot start acquisition: ", TakeError(&error)));
    }
  }
  if (!status.ok()) {
    Release(c, true);
    return status;
  }
  const int64_t now = NowMonotonicNs();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_frame_mono_ns_ = now;
    health_.exposure_s = exposure_s_;
    health_.gain_db = gain_db_;
  }
  SetState(CameraState::kStarting, "connected, waiting for the first frame");
  TTV_LOG(INFO) << "aravis: camera " << c->label << " connected";
  return Status::Ok();
}

Status CameraWorker::ApplyExposure(ArvCamera* camera, double exposure_s) {
  GError* error = nullptr;
  if (!arv_camera_is_exposure_time_available(camera, &error)) {
    g_clear_error(&error);
    TTV_LOG(WARNING) << "aravis: camera " << options_.name
                     << " has no exposure time; exposure_s ignored";
    return Status::Ok();
  }
  if (arv_camera_is_exposure_auto_available(camera, nullptr)) {
    arv_camera_set_exposure_time_auto(camera, ARV_AUTO_OFF, &error);
    g_clear_error(&error);
  }
  arv_camera_set_exposure_time(camera, exposure_s * 1e6, &error);
  if (error != nullptr) {
    double lo = 0.0, hi = 0.0;
    GError* bounds_error = nullptr;
    arv_camera_get_exposure_time_bounds(camera, &lo, &hi, &bounds_error);
    g_clear_error(&bounds_error);
    return SettingFailed("exposure_s",
                         StrCat("camera ", options_.name, " rejects ", exposure_s, " s (range ",
                                lo * 1e-6, " to ", hi * 1e-6, " s)"),
                         &error);
  }
  return Status::Ok();
}

Status CameraWorker::ApplyGain(ArvCamera* camera, double gain_db) {
  GError* error = nullptr;
  if (!arv_camera_is_gain_available(camera, &error)) {
    g_clear_error(&error);
    TTV_LOG(WARNING) << "aravis: camera " << options_.name << " has no gain; gain_db ignored";
    return Status::Ok();
  }
  if (arv_camera_is_gain_auto_available(camera, nullptr)) {
    arv_camera_set_gain_auto(camera, ARV_AUTO_OFF, &error);
    g_clear_error(&error);
  }
  arv_camera_set_gain(camera, gain_db, &error);
  if (error != nullptr) {
    double lo = 0.0, hi = 0.0;
    GError* bounds_error = nullptr;
    arv_camera_get_gain_bounds(camera, &lo, &hi, &bounds_error);
    g_clear_error(&bounds_error);
    return SettingFailed(
        "gain_db",
        StrCat("camera ", options_.name, " rejects ", gain_db, " (range ", lo, " to ", hi, ")"),
        &error);
  }
  return Status::Ok();
}

void CameraWorker::ReadBack(ArvCamera* camera) {
  GError* error = nullptr;
  if (arv_camera_is_exposure_time_available(camera, nullptr)) {
    const double us = arv_camera_get_exposure_time(camera, &error);
    if (error == nullptr && us > 0.0) exposure_s_ = us * 1e-6;
    g_clear_error(&error);
    auto_exposure_ = arv_camera_is_exposure_auto_available(camera, nullptr) &&
                     arv_camera_get_exposure_time_auto(camera, nullptr) != ARV_AUTO_OFF;
  }
  if (arv_camera_is_gain_available(camera, nullptr)) {
    const double gain = arv_camera_get_gain(camera, &error);
    if (error == nullptr) gain_db_ = gain;
    g_clear_error(&error);
  }
  std::lock_guard<std::mutex> lock(mutex_);
  health_.exposure_s = exposure_s_;
  health_.gain_db = gain_db_;
}

Status CameraWorker::Configure(Connection* c) {
  ArvCamera* camera = c->camera;
  GError* error = nullptr;
  arv_camera_stop_acquisition(camera, &error);  // in case it was left running
  g_clear_error(&error);

  if (options_.binning != 1) {
    if (arv_camera_is_binning_available(camera, nullptr)) {
      arv_camera_set_binning(camera, options_.binning, options_.binning, &error);
      if (error != nullptr) {
        return SettingFailed(
            "binning", StrCat("camera ", options_.name, " rejects ", options_.binning), &error);
      }
    } else {
      TTV_LOG(WARNING) << "aravis: camera " << options_.name << " has no binning; binning ignored";
    }
  }

  const std::vector<std::string> formats = Entries(camera, "PixelFormat");
  std::string format = options_.pixel_format;
  if (format.empty()) {
    for (const std::string& preferred : PreferredFormats(rig_camera_.pixel_format)) {
      if (Has(formats, preferred)) {
        format = preferred;
        break;
      }
    }
    if (format.empty()) {
      TTV_LOG(WARNING) << "aravis: camera " << options_.name << " offers none of "
                       << Join(PreferredFormats(rig_camera_.pixel_format)) << " (" << Join(formats)
                       << "); its pixel format is left as set";
    }
  } else if (!formats.empty() && !Has(formats, format)) {
    return Status::BadField("pixel_format", StrCat("camera ", options_.name, " has no ", format,
                                                   " (it offers ", Join(formats), ")"));
  }
  if (!format.empty()) {
    arv_camera_set_pixel_format_from_string(camera, format.c_str(), &error);
    if (error != nullptr) {
      return SettingFailed("pixel_format", StrCat("camera ", options_.name, " rejects ", format),
                           &error);
    }
  }

  if (FeatureAvailable(camera, "Width") && FeatureAvailable(camera, "Height")) {
    int width = options_.roi_width, height = options_.roi_height;
    int lo = 0, hi = 0;
    if (width == 0) {
      arv_camera_get_width_bounds(camera, &lo, &hi, &error);
      width = hi;
      g_clear_error(&error);
    }
    if (height == 0) {
      arv_camera_get_height_bounds(camera, &lo, &hi, &error);
      height = hi;
      g_clear_error(&error);
    }
    const int x = options_.roi_width == 0 ? 0 : options_.roi_x;
    const int y = options_.roi_height == 0 ? 0 : options_.roi_y;
    if (width > 0 && height > 0) {
      arv_camera_set_region(camera, x, y, width, height, &error);
      if (error != nullptr) {
        return SettingFailed("roi_width",
                             StrCat("camera ", options_.name, " rejects the region ", width, "x",
                                    height, "+", x, "+", y),
                             &error);
      }
    }
  }
  int x = 0, y = 0, width = 0, height = 0;
  arv_camera_get_region(camera, &x, &y, &width, &height, &error);
  g_clear_error(&error);
  if (width != rig_camera_.model.image_width || height != rig_camera_.model.image_height) {
    return Status::BadField(
        "roi_width", StrCat("camera ", options_.name, " delivers ", width, "x", height,
                            " but rig.yaml calibrates it at ", rig_camera_.model.image_width, "x",
                            rig_camera_.model.image_height));
  }

  const std::vector<std::string> modes = Entries(camera, "AcquisitionMode");
  if (Has(modes, "Continuous")) {
    arv_camera_set_acquisition_mode(camera, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
    g_clear_error(&error);
  }

  const std::vector<std::string> sources = Entries(camera, "TriggerSource");
  const bool trigger_mode = FeatureAvailable(camera, "TriggerMode");
  switch (trigger_) {
    case Trigger::kFree:
      if (trigger_mode) {
        arv_camera_clear_triggers(camera, &error);
        if (error != nullptr) {
          return SettingFailed("trigger", StrCat("camera ", options_.name, " cannot free-run"),
                               &error);
        }
      }
      if (arv_camera_is_frame_rate_available(camera, nullptr)) {
        arv_camera_set_frame_rate(camera, frame_rate_, &error);
        if (error != nullptr) {
          double lo = 0.0, hi = 0.0;
          GError* bounds_error = nullptr;
          arv_camera_get_frame_rate_bounds(camera, &lo, &hi, &bounds_error);
          g_clear_error(&bounds_error);
          return SettingFailed("frame_rate",
                               StrCat("camera ", options_.name, " rejects ", frame_rate_,
                                      " Hz (range ", lo, " to ", hi, ")"),
                               &error);
        }
        const double actual = arv_camera_get_frame_rate(camera, &error);
        g_clear_error(&error);
        if (std::abs(actual - frame_rate_) > 0.01 * frame_rate_) {
          TTV_LOG(WARNING) << "aravis: camera " << options_.name << " runs at " << actual
                           << " Hz, not " << frame_rate_ << " Hz";
        }
      } else {
        TTV_LOG(WARNING) << "aravis: camera " << options_.name
                         << " has no frame rate control; it free-runs at its own rate";
      }
      break;
    case Trigger::kSoftware:
    case Trigger::kLine0: {
      const char* source = trigger_ == Trigger::kSoftware ? "Software" : "Line0";
      if (!trigger_mode || !Has(sources, source)) {
        return Status::BadField("trigger", StrCat("camera ", options_.name, " has no ", source,
                                                  " trigger (trigger sources: ",
                                                  sources.empty() ? "none" : Join(sources), ")"));
      }
      arv_camera_set_trigger(camera, source, &error);
      if (error != nullptr) {
        return SettingFailed("trigger",
                             StrCat("camera ", options_.name, " rejects the ", source, " trigger"),
                             &error);
      }
      break;
    }
  }

  double exposure_s = 0.0, gain_db = 0.0;
  {
    std::lock_guard<std::mutex> lock(mutex_);  // SetControl may change them
    exposure_s = options_.exposure_s;
    gain_db = options_.gain_db;
  }
  if (exposure_s > 0.0) TTV_RETURN_IF_ERROR(ApplyExposure(camera, exposure_s));
  if (gain_db >= 0.0) TTV_RETURN_IF_ERROR(ApplyGain(camera, gain_db));
  exposure_s_ = rig_camera_.exposure_s;
  ReadBack(camera);

  if (arv_camera_is_gv_device(camera)) {
    arv_camera_gv_set_packet_size_adjustment(camera, ARV_GV_PACKET_SIZE_ADJUSTMENT_ON_FAILURE);
    arv_camera_gv_set_packet_size(camera, options_.packet_size, &error);
    if (error != nullptr) {
      return SettingFailed(
          "packet_size",
          StrCat("camera ", options_.name, " rejects ", options_.packet_size, " bytes"), &error);
    }
  }
  const char* pixel_format = arv_camera_get_pixel_format_as_string(camera, nullptr);
  TTV_LOG(INFO) << "aravis: camera " << c->label << ": " << width << "x" << height << " "
                << (pixel_format ? pixel_format : "?") << ", trigger " << options_.trigger << ", "
                << frame_rate_ << " Hz, exposure " << exposure_s_ * 1e6 << " us, gain " << gain_db_;
  return Status::Ok();
}

void CameraWorker::Release(Connection* c, bool alive) {
  if (c->camera != nullptr && c->lost_handler != 0) {
    g_signal_handler_disconnect(arv_camera_get_device(c->camera), c->lost_handler);
    c->lost_handler = 0;
  }
  if (alive) {
    if (c->camera != nullptr) {
      GError* error = nullptr;
      arv_camera_stop_acquisition(c->camera, &error);
      g_clear_error(&error);
    }
    if (c->stream != nullptr) g_object_unref(c->stream);
    if (c->camera != nullptr) g_object_unref(c->camera);
  } else {
    source_->Reap(c->camera, c->stream);
  }
  c->camera = nullptr;
  c->stream = nullptr;
}

cv::Mat* CameraWorker::PoolImage(int rows, int cols, int type) {
  for (cv::Mat& image : pool_) {
    // Only the pool holds it: the reader is done with it.
    if (image.u != nullptr && __atomic_load_n(&image.u->refcount, __ATOMIC_ACQUIRE) == 1 &&
        image.rows == rows && image.cols == cols && image.type() == type) {
      return &image;
    }
  }
  if (pool_.size() < kImagePool) {
    pool_.emplace_back(rows, cols, type);
    return &pool_.back();
  }
  // Every pooled image is still in use: replace the first one that does not fit or is busy
  // (the reader keeps its reference; the pool forgets it).
  pool_.front() = cv::Mat(rows, cols, type);
  std::rotate(pool_.begin(), pool_.begin() + 1, pool_.end());
  return &pool_.back();
}

bool CameraWorker::HandleBuffer(ArvBuffer* buffer, std::string* error) {
  uint64_t dropped = 0;
  uint64_t incomplete = 0;  // of dropped: arrived but unusable
  const uint64_t id = arv_buffer_get_frame_id(buffer);
  if (last_frame_id_) {
    const uint64_t step = FrameIdStep(*last_frame_id_, id);
    if (step > 1) {
      dropped += step - 1;
      TTV_LOG(DEBUG) << "aravis: camera " << options_.name << ": frames " << *last_frame_id_ + 1
                     << " to " << id - 1 << " missing";
    }
  }
  last_frame_id_ = id;
  const ArvBufferStatus status = arv_buffer_get_status(buffer);
  const ArvBufferPayloadType payload = arv_buffer_get_payload_type(buffer);
  const bool image = payload == ARV_BUFFER_PAYLOAD_TYPE_IMAGE ||
                     payload == ARV_BUFFER_PAYLOAD_TYPE_EXTENDED_CHUNK_DATA;
  cv::Mat frame;
  int64_t timestamp = -1;
  if (status == ARV_BUFFER_STATUS_SUCCESS && image) {
    // Arrivals, the camera clock's map and the frame-set assembly run on the monotonic clock;
    // the sets become host timestamps when Read hands them over (core/time.h).
    const int64_t system = static_cast<int64_t>(arv_buffer_get_system_timestamp(buffer));
    // (A step of the realtime clock between the first packet and now would move a converted
    // arrival by the step: one that is not shortly before now is replaced by now.)
    const int64_t now_mono = NowMonotonicNs();
    int64_t arrival = system > 0 ? MonotonicFromHostNs(system) : now_mono;
    if (arrival > now_mono || arrival < now_mono - kMaxArrivalAgeNs) arrival = now_mono;
    int64_t stamp = static_cast<int64_t>(arv_buffer_get_timestamp(buffer));
    if (stamp == 0) stamp = arrival;  // no camera clock: the arrival stands for it
    timestamp = clock_.Map(stamp, arrival, SecondsToNanos(exposure_s_));

    size_t size = 0;
    const auto* data = static_cast<const uint8_t*>(arv_buffer_get_image_data(buffer, &size));
    const int width = arv_buffer_get_image_width(buffer);
    const int height = arv_buffer_get_image_height(buffer);
    const ArvPixelFormat format = arv_buffer_get_image_pixel_format(buffer);
    gint x_padding = 0, y_padding = 0;
    arv_buffer_get_image_padding(buffer, &x_padding, &y_padding);
    const size_t bytes_per_pixel = ARV_PIXEL_FORMAT_BIT_PER_PIXEL(format) / 8;
    const size_t stride =
        static_cast<size_t>(width) * bytes_per_pixel + static_cast<size_t>(std::max(0, x_padding));
    if (width != rig_camera_.model.image_width || height != rig_camera_.model.image_height) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++health_.frames_dropped;
      ++health_.frames_incomplete;
      *error = StrCat("delivers ", width, "x", height, " images, rig.yaml calibrates it at ",
                      rig_camera_.model.image_width, "x", rig_camera_.model.image_height);
      return false;
    }
    if (data == nullptr || bytes_per_pixel == 0 ||
        size < stride * static_cast<size_t>(height - 1) +
                   static_cast<size_t>(width) * bytes_per_pixel) {
      ++dropped;
      ++incomplete;
    } else {
      const bool color = rig_camera_.pixel_format == PixelFormat::kBgr8;
      cv::Mat* pooled = PoolImage(height, width, color ? CV_8UC3 : CV_8UC1);
      if (!ToRigImage(data, width, height, stride, format, rig_camera_.pixel_format, pooled,
                      error)) {
        return false;
      }
      frame = *pooled;
    }
  } else {
    ++dropped;
    // Missing packets, a payload larger than the buffer, a timeout: the frame came, unusable.
    if (status != ARV_BUFFER_STATUS_ABORTED && status != ARV_BUFFER_STATUS_CLEARED) ++incomplete;
    TTV_LOG(DEBUG) << "aravis: camera " << options_.name << ": frame " << id << " dropped (status "
                   << static_cast<int>(status) << ", payload type " << static_cast<int>(payload)
                   << ")";
  }
  const int64_t now = NowMonotonicNs();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    health_.frames_dropped += dropped;
    health_.frames_incomplete += incomplete;
    if (!frame.empty()) {
      ++health_.frames;
      health_.last_timestamp_ns = HostFromMonotonicNs(timestamp);
      health_.state = CameraState::kStreaming;
      health_.message.clear();
      last_frame_mono_ns_ = now;
      recent_mono_ns_.push_back(now);
      while (!recent_mono_ns_.empty() && recent_mono_ns_.front() < now - kNanosPerSecond) {
        recent_mono_ns_.pop_front();
      }
    }
  }
  if (!frame.empty()) source_->OnFrame(rig_index_, timestamp, std::move(frame));
  return true;
}

void CameraWorker::ApplyPendingControl(Connection* c) {
  std::optional<CameraControl> control;
  uint64_t serial = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    control.swap(pending_control_);
    serial = control_serial_;
  }
  if (!control) return;
  Status status;
  if (control->exposure_s) status = ApplyExposure(c->camera, *control->exposure_s);
  if (status.ok() && control->gain_db) status = ApplyGain(c->camera, *control->gain_db);
  ReadBack(c->camera);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    control_status_ = status;
    control_done_ = serial;
  }
  changed_.notify_all();
}

CameraState CameraWorker::Stream(Connection* c, std::string* message) {
  int64_t next_trigger = NowMonotonicNs();
  int64_t last_alive = NowMonotonicNs();  // the newest buffer of any status
  int64_t last_check = last_alive;
  while (!stop_) {
    ApplyPendingControl(c);
    int64_t now = NowMonotonicNs();
    int64_t wait = kPollNs;
    if (trigger_ == Trigger::kSoftware) {
      if (now >= next_trigger) {
        GError* error = nullptr;
        arv_camera_software_trigger(c->camera, &error);
        if (error != nullptr) {
          TTV_LOG(DEBUG) << "aravis: camera " << options_.name
                         << ": trigger: " << TakeError(&error);
        }
        next_trigger += period_ns_;
        if (next_trigger < now) next_trigger = now + period_ns_;  // fell behind: no burst
      }
      wait = std::clamp<int64_t>(next_trigger - now, 0, kPollNs);
    }
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(c->stream, static_cast<guint64>(wait / 1000));
    now = NowMonotonicNs();
    if (buffer != nullptr) {
      last_alive = now;
      std::string error;
      const bool ok = HandleBuffer(buffer, &error);
      arv_stream_push_buffer(c->stream, buffer);
      if (!ok) {
        // Images that do not fit the rig camera: not worth retrying soon.
        Release(c, true);
        *message = error;
        return CameraState::kError;
      }
    }
    if (control_lost_) {
      *message = "control lost (Aravis heartbeat)";
      Release(c, false);
      return CameraState::kDisconnected;
    }
    if (now - last_alive > lost_ns_) {
      if (trigger_ != Trigger::kLine0) {
        *message = StrCat("no frame for ", (now - last_alive) / kMs, " ms");
        Release(c, false);
        return CameraState::kDisconnected;
      }
      // A hardware trigger may just have stopped: check the camera itself once a second.
      if (now - last_check > kRetryNs) {
        last_check = now;
        if (c->gige_address && !ProbeGigE(*c->gige_address, kProbeTimeoutNs)) {
          *message = StrCat("no frame for ", (now - last_alive) / kMs, " ms and no answer to GVCP");
          Release(c, false);
          return CameraState::kDisconnected;
        }
      }
    }
    if (auto_exposure_ && now - last_check > kRetryNs) {
      last_check = now;
      ReadBack(c->camera);
    }
  }
  // Stopping: a camera that went quiet may be gone, and stopping it would wait for GVCP
  // timeouts; it is released in the background instead.
  Release(c, NowMonotonicNs() - last_alive < std::max<int64_t>(3 * period_ns_, 300 * kMs));
  return CameraState::kDisconnected;
}

// ---------------------------------------------------------------------------------------------
// AravisSource

Result<std::unique_ptr<FrameSource>> AravisSource::Create(const SourceOptions& options) {
  if (options.type != SourceType::kAravis) return Status::Invalid("not an aravis source");
  if (options.cameras.empty())
    return Status::BadField("cameras", "type aravis needs at least one camera");
  for (size_t i = 0; i < options.cameras.size(); ++i) {
    const Status status = options.cameras[i].Check();
    if (!status.ok()) {
      return Status::BadField(StrCat("cameras[", i, "].", status.field()), status.message());
    }
  }
  Result<Rig> rig = ReadRig(options.rig);
  if (!rig.ok()) return rig.status();
  std::unique_ptr<AravisSource> source(new AravisSource());
  source->rig_ = *rig;
  std::vector<std::string> names;
  for (const RigCamera& camera : rig->cameras) names.push_back(camera.model.name);
  std::vector<bool> fed(rig->cameras.size(), false);
  for (size_t i = 0; i < options.cameras.size(); ++i) {
    const AravisCameraOptions& camera = options.cameras[i];
    const auto it = std::find(names.begin(), names.end(), camera.name);
    if (it == names.end()) {
      return Status::BadField(
          StrCat("cameras[", i, "].name"),
          StrCat(options.rig, " has no camera ", camera.name, " (it has ", Join(names), ")"));
    }
    const size_t index = static_cast<size_t>(it - names.begin());
    if (fed[index]) {
      return Status::BadField(StrCat("cameras[", i, "].name"),
                              StrCat("camera ", camera.name, " is listed twice"));
    }
    fed[index] = true;
    const double rate = camera.frame_rate > 0.0 ? camera.frame_rate : rig->frame_rate;
    source->workers_.push_back(
        std::make_unique<CameraWorker>(source.get(), index, camera, rig->cameras[index], rate));
  }
  for (size_t i = 0; i < fed.size(); ++i) {
    if (!fed[i]) {
      TTV_LOG(WARNING) << "aravis: rig camera " << names[i]
                       << " has no source.cameras entry; its images stay empty";
    }
  }
  FrameSetAssemblerOptions assembly;
  assembly.num_cameras = static_cast<int>(rig->cameras.size());
  assembly.period_ns = SecondsToNanos(1.0 / rig->frame_rate);
  source->assembler_ = std::make_unique<FrameSetAssembler>(assembly);
  source->dropped_sets_.assign(rig->cameras.size(), 0);
  source->reaper_ = std::thread([s = source.get()] { s->ReaperLoop(); });
  for (auto& worker : source->workers_) worker->Start();
  // A camera that is there but rejects its settings fails the start; an absent one does not.
  const int64_t deadline = NowMonotonicNs() + 10 * kNanosPerSecond;
  for (size_t i = 0; i < source->workers_.size(); ++i) {
    const Status status =
        source->workers_[i]->WaitFirstAttempt(std::max<int64_t>(0, deadline - NowMonotonicNs()));
    if (!status.ok()) {
      source->Stop();
      return Status::BadField(StrCat("cameras[", i, "].", status.field()), status.message());
    }
  }
  return std::unique_ptr<FrameSource>(std::move(source));
}

void AravisSource::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
  }
  ready_cv_.notify_all();
  for (auto& worker : workers_) worker->Stop();
  {
    std::lock_guard<std::mutex> lock(reap_mutex_);
    reap_stop_ = true;
  }
  reap_cv_.notify_all();
  if (reaper_.joinable()) reaper_.join();
}

void AravisSource::Reap(ArvCamera* camera, ArvStream* stream) {
  {
    std::lock_guard<std::mutex> lock(reap_mutex_);
    reap_.emplace_back(camera, stream);
  }
  reap_cv_.notify_all();
}

void AravisSource::ReaperLoop() {
  std::unique_lock<std::mutex> lock(reap_mutex_);
  for (;;) {
    reap_cv_.wait(lock, [this] { return reap_stop_ || !reap_.empty(); });
    while (!reap_.empty()) {
      const auto [camera, stream] = reap_.back();
      reap_.pop_back();
      lock.unlock();
      if (stream != nullptr) g_object_unref(stream);
      if (camera != nullptr) g_object_unref(camera);
      lock.lock();
    }
    if (reap_stop_) return;
  }
}

void AravisSource::PollLocked(int64_t now_ns) {
  std::vector<AssembledSet> sets;
  assembler_->Poll(now_ns, &sets);
  for (AssembledSet& set : sets) {
    ready_.push_back({std::move(set), now_ns});
    while (ready_.size() > kMaxReadySets) {
      const AssembledSet& old = ready_.front().set;
      for (size_t c = 0; c < old.timestamps_ns.size(); ++c)
        dropped_sets_[c] += old.timestamps_ns[c] >= 0;
      ready_.pop_front();
    }
  }
}

void AravisSource::OnFrame(size_t rig_index, int64_t timestamp_ns, cv::Mat image) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const int64_t now = NowMonotonicNs();
    AssemblerFrame frame;
    frame.timestamp_ns = timestamp_ns;
    frame.arrival_ns = now;
    frame.image = std::move(image);
    if (!assembler_->Add(static_cast<int>(rig_index), std::move(frame))) {
      TTV_LOG(DEBUG) << "aravis: camera " << rig_.cameras[rig_index].model.name
                     << ": a frame came too late for its set (dropped)";
    }
    PollLocked(now);
  }
  ready_cv_.notify_all();
}

void AravisSource::OnLost(size_t rig_index) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    assembler_->Forget(static_cast<int>(rig_index));
    PollLocked(NowMonotonicNs());
  }
  ready_cv_.notify_all();
}

FrameSource::Next AravisSource::Read(int64_t timeout_ns, SourceFrameSet* out) {
  std::unique_lock<std::mutex> lock(mutex_);
  const int64_t deadline = NowMonotonicNs() + timeout_ns;
  for (;;) {
    if (stopped_) return Next::kEnd;
    PollLocked(NowMonotonicNs());
    if (!ready_.empty()) {
      Ready& ready = ready_.front();
      out->frame = sequence_++;
      out->images = std::move(ready.set.images);
      const int64_t offset_ns = HostOffsetNs();
      out->timestamps_ns = std::move(ready.set.timestamps_ns);
      ShiftTimestamps(&out->timestamps_ns, offset_ns);
      out->received_ns = ready.complete_ns + offset_ns;
      ready_.pop_front();
      return Next::kFrameSet;
    }
    int64_t wait = deadline - NowMonotonicNs();
    if (wait <= 0) return Next::kTimeout;
    if (const std::optional<int64_t> due = assembler_->Deadline()) {
      wait = std::min(wait, std::max<int64_t>(0, *due - NowMonotonicNs()) + 1);
    }
    ready_cv_.wait_for(lock, std::chrono::nanoseconds(wait));
  }
}

std::vector<CameraHealth> AravisSource::Health() const {
  std::vector<CameraHealth> health(rig_.cameras.size());
  for (size_t i = 0; i < health.size(); ++i) {
    health[i].name = rig_.cameras[i].model.name;
    health[i].state = CameraState::kDisconnected;
    health[i].message = "no source.cameras entry";
    health[i].exposure_s = rig_.cameras[i].exposure_s;
  }
  for (const auto& worker : workers_) health[worker->rig_index()] = worker->Health();
  std::lock_guard<std::mutex> lock(mutex_);
  for (size_t i = 0; i < health.size(); ++i) {
    health[i].frames_dropped += assembler_->dropped(static_cast<int>(i)) + dropped_sets_[i];
  }
  return health;
}

Status AravisSource::SetControl(const std::string& camera, const CameraControl& control) {
  for (auto& worker : workers_) {
    if (worker->name() == camera) return worker->SetControl(control);
  }
  return Status::NotFound(StrCat("no aravis camera ", camera));
}

}  // namespace

Result<std::unique_ptr<FrameSource>> CreateAravisSource(const SourceOptions& options) {
  return AravisSource::Create(options);
}

}  // namespace ttv

#endif  // TTV_ARAVIS_ENABLED
