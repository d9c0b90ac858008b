// fake_gige_camera: one camera of the simulated rig served as a GigE Vision camera, through
// Aravis' own GV fake camera (GVCP control on UDP port 3956 of --address, GVSP stream), for the
// Aravis source's end-to-end tests and for trying `ttvision serve` with source type aravis
// without cameras.
//
//   fake_gige_camera --address 127.0.0.2 --serial SIM1 --camera cam1 [--scenario rally]
//       [--seed N] [--size 320x256] [--fps 50] [--pixel-format Mono8|BayerRG8|RGB8]
//       [--frames N] [--clock-offset-s S] [--drift-ppm P] [--truth FILE]
//   fake_gige_camera --write-rig rig.yaml [--scenario ...] [--size ...] [--fps ...]
//       [--pixel-format ...]
//
// Prints "ready ..." on stdout once it serves, then runs until SIGINT or SIGTERM. Faults for
// the fault-injection tests come as lines on stdin, each answered "ok LINE" on stdout:
//   loss R        Aravis' own packet loss: each GVSP packet is dropped with probability R
//                 (frames then arrive with missing packets, or not at all)
//   size WxH      the camera streams WxH images from now on (the wrong size for its rig.yaml)
//   restore       no loss, the configured size
// A client that configures the camera's region again (a reconnect) also ends a `size` fault.
// Aravis' fake
// camera produces a frame about every frame period (its thread wakes on multiples of the period of
// the host's realtime clock, give or take a few milliseconds) and sends it a few milliseconds
// later (the "readout"). A frame produced at host realtime T ends its exposure at T (--truth FILE
// writes each T, in ns, one per line) and shows the simulator's frame of the rig camera --camera
// whose index is
//     round(T / frame period) mod (the scenario's frames, or --frames)
// so that several fake cameras show the same instant of the scene, and a test can render the
// frame a timestamp stands for. The frame's GVSP timestamp is the start of its exposure on the
// fake camera's own clock: CLOCK_MONOTONIC x (1 + drift) + offset, in nanoseconds (tick
// frequency 1 GHz), as a real camera counts from its power-up. The image is converted to the
// pixel format the client selected (Mono8, BayerRG8, RGB8; Mono16 is not served), cropped at the
// region's offset. The GenICam is Aravis' fake camera: ExposureTimeAbs (us), GainRaw (0-10),
// AcquisitionFrameRate, TriggerMode/TriggerSource (Software, Line0), Width/Height/OffsetX/Y
// (the sensor is the simulator's image size), BinningHorizontal/Vertical (accepted, ignored).
//
// Several fake cameras on one host need one address each, and any 127.x.y.z reaches the
// loopback interface on Linux. Aravis' fake camera only binds an address that some interface
// has, so for a 127.x address that no interface carries this program presents an alias of "lo"
// with that address to Aravis (it wraps getifaddrs; nothing on the host is changed).
#include <arpa/inet.h>
#include <arv.h>
#include <dlfcn.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <signal.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/rig.h"
#include "core/time.h"
#include "sim/simulator.h"

namespace {

// ---- the loopback alias -----------------------------------------------------------------------

struct Alias {
  ifaddrs entry{};
  sockaddr_in address{}, netmask{}, broadcast{};
  char name[IFNAMSIZ] = "lo";
};

std::mutex alias_mutex;
std::string alias_address;       // the 127.x address to present; empty: none
std::set<ifaddrs*> alias_nodes;  // nodes this wrapper allocated

using GetIfAddrs = int (*)(ifaddrs**);
using FreeIfAddrs = void (*)(ifaddrs*);

GetIfAddrs RealGetIfAddrs() {
  static GetIfAddrs real = reinterpret_cast<GetIfAddrs>(dlsym(RTLD_NEXT, "getifaddrs"));
  return real;
}
FreeIfAddrs RealFreeIfAddrs() {
  static FreeIfAddrs real = reinterpret_cast<FreeIfAddrs>(dlsym(RTLD_NEXT, "freeifaddrs"));
  return real;
}

bool HasAddress(ifaddrs* list, const in_addr& address) {
  for (ifaddrs* i = list; i != nullptr; i = i->ifa_next) {
    if (i->ifa_addr != nullptr && i->ifa_addr->sa_family == AF_INET &&
        reinterpret_cast<sockaddr_in*>(i->ifa_addr)->sin_addr.s_addr == address.s_addr) {
      return true;
    }
  }
  return false;
}

}  // namespace

// Aravis (libaravis' calls resolve to these definitions of the executable) sees the real
// interfaces plus, first, "lo" with the alias address.
extern "C" int getifaddrs(ifaddrs** out) noexcept {
  const int result = RealGetIfAddrs()(out);
  std::lock_guard<std::mutex> lock(alias_mutex);
  in_addr address{};
  if (result != 0 || alias_address.empty() ||
      inet_pton(AF_INET, alias_address.c_str(), &address) != 1 || HasAddress(*out, address)) {
    return result;
  }
  auto* alias = new Alias();
  alias->address.sin_family = AF_INET;
  alias->address.sin_addr = address;
  alias->netmask.sin_family = AF_INET;
  alias->netmask.sin_addr.s_addr = htonl(0xff000000u);
  alias->broadcast = alias->address;  // no subnet broadcast on loopback
  alias->entry.ifa_name = alias->name;
  alias->entry.ifa_flags = IFF_UP | IFF_LOOPBACK | IFF_RUNNING;
  alias->entry.ifa_addr = reinterpret_cast<sockaddr*>(&alias->address);
  alias->entry.ifa_netmask = reinterpret_cast<sockaddr*>(&alias->netmask);
  alias->entry.ifa_broadaddr = reinterpret_cast<sockaddr*>(&alias->broadcast);
  alias->entry.ifa_next = *out;
  *out = &alias->entry;
  alias_nodes.insert(&alias->entry);
  return 0;
}

extern "C" void freeifaddrs(ifaddrs* list) noexcept {
  {
    std::lock_guard<std::mutex> lock(alias_mutex);
    if (alias_nodes.erase(list) != 0) {
      ifaddrs* rest = list->ifa_next;
      delete reinterpret_cast<Alias*>(list);  // entry is Alias' first member
      list = rest;
    }
  }
  if (list != nullptr) RealFreeIfAddrs()(list);
}

namespace {

// ---- the camera -------------------------------------------------------------------------------

struct Args {
  std::string address = "127.0.0.1";
  std::string serial;
  std::string camera;
  std::string scenario = "rally";
  long long seed = -1;
  int width = 320, height = 256;
  double fps = 50.0;
  std::string pixel_format = "Mono8";
  int frames = 0;
  double clock_offset_s = 1000.0;
  double drift_ppm = 0.0;
  std::string write_rig;
  std::string truth;
};

[[noreturn]] void Usage(const std::string& problem) {
  std::cerr
      << "fake_gige_camera: " << problem << "\n"
      << "usage: fake_gige_camera --address IP --serial S --camera NAME [--scenario NAME|FILE]\n"
      << "         [--seed N] [--size WxH] [--fps HZ] [--pixel-format Mono8|BayerRG8|RGB8]\n"
      << "         [--frames N] [--clock-offset-s S] [--drift-ppm P] [--truth FILE]\n"
      << "       fake_gige_camera --write-rig FILE [--scenario ...] [--size ...] [--fps ...]\n"
      << "         [--pixel-format ...]\n";
  std::exit(2);
}

Args Parse(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string key = argv[i];
    if (key == "--help" || key == "-h") Usage("a simulated GigE Vision camera");
    if (i + 1 >= argc) Usage(key + " needs a value");
    const std::string value = argv[++i];
    char* end = nullptr;
    auto number = [&](double* out) {
      *out = std::strtod(value.c_str(), &end);
      if (*end != '\0') Usage(key + ": expected a number, got " + value);
    };
    if (key == "--address") {
      args.address = value;
    } else if (key == "--serial") {
      args.serial = value;
    } else if (key == "--camera") {
      args.camera = value;
    } else if (key == "--scenario") {
      args.scenario = value;
    } else if (key == "--seed") {
      args.seed = std::strtoll(value.c_str(), &end, 10);
      if (*end != '\0' || args.seed < 0) Usage("--seed: expected an integer >= 0");
    } else if (key == "--size") {
      char x = 0, rest = 0;
      if (std::sscanf(value.c_str(), "%d%c%d%c", &args.width, &x, &args.height, &rest) != 3 ||
          x != 'x') {
        Usage("--size: expected WxH, e.g. 320x256");
      }
    } else if (key == "--fps") {
      number(&args.fps);
      if (!(args.fps > 0.0 && args.fps <= 1000.0)) Usage("--fps: expected (0, 1000]");
    } else if (key == "--pixel-format") {
      args.pixel_format = value;
      if (value != "Mono8" && value != "BayerRG8" && value != "RGB8") {
        Usage("--pixel-format: Mono8 | BayerRG8 | RGB8");
      }
    } else if (key == "--frames") {
      args.frames = std::atoi(value.c_str());
      if (args.frames < 0) Usage("--frames: expected >= 0");
    } else if (key == "--clock-offset-s") {
      number(&args.clock_offset_s);
    } else if (key == "--drift-ppm") {
      number(&args.drift_ppm);
    } else if (key == "--truth") {
      args.truth = value;
    } else if (key == "--write-rig") {
      args.write_rig = value;
    } else {
      Usage("unknown option " + key);
    }
  }
  if (args.write_rig.empty()) {
    if (args.serial.empty()) Usage("--serial is required");
    if (args.camera.empty()) Usage("--camera is required");
    if (args.serial.size() >= 16) Usage("--serial: at most 15 characters");
  }
  return args;
}

ttv::PixelFormat RigFormat(const std::string& genicam) {
  return genicam == "Mono8"      ? ttv::PixelFormat::kMono8
         : genicam == "BayerRG8" ? ttv::PixelFormat::kBayerRg8
                                 : ttv::PixelFormat::kBgr8;
}

// BayerRG8 mosaic (R G / G B) of a BGR image.
cv::Mat Mosaic(const cv::Mat& bgr) {
  cv::Mat out(bgr.size(), CV_8UC1);
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* in = bgr.ptr<cv::Vec3b>(y);
    uint8_t* o = out.ptr<uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      const int channel = (y % 2 == 0) ? (x % 2 == 0 ? 2 : 1) : (x % 2 == 0 ? 1 : 0);
      o[x] = in[x][channel];
    }
  }
  return out;
}

// The simulator's image (BGR, or the BayerRG8 mosaic when rendered so) in `format`.
cv::Mat Convert(const cv::Mat& image, ArvPixelFormat format) {
  cv::Mat bgr;
  if (image.channels() == 1) {
    if (format == ARV_PIXEL_FORMAT_BAYER_RG_8) return image;
    cv::cvtColor(image, bgr, cv::COLOR_BayerBG2BGR);
  } else {
    bgr = image;
  }
  cv::Mat out;
  if (format == ARV_PIXEL_FORMAT_MONO_8) {
    cv::cvtColor(bgr, out, cv::COLOR_BGR2GRAY);
  } else if (format == ARV_PIXEL_FORMAT_RGB_8_PACKED) {
    cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
  } else if (format == ARV_PIXEL_FORMAT_BAYER_RG_8) {
    out = Mosaic(bgr);
  }
  return out;  // empty: a format this program does not serve
}

struct Camera {
  Args args;
  std::unique_ptr<ttv::sim::Simulator> simulator;
  size_t index = 0;  // of --camera in the rig
  int64_t period_ns = 0;
  uint64_t num_frames = 1;
  std::vector<cv::Mat> frames;  // pre-rendered (--frames)
  ArvFakeCamera* fake = nullptr;
  int64_t mono_epoch_ns = 0;
  // Last converted frame, reused while the index and format stay.
  uint64_t cached_index = ~0ull;
  ArvPixelFormat cached_format = 0;
  cv::Mat cached;
  uint64_t served = 0;
  FILE* truth = nullptr;  // --truth
};

cv::Mat Render(Camera* camera, uint64_t index) {
  if (!camera->frames.empty()) return camera->frames[index % camera->frames.size()];
  return camera->simulator->Render(index).images[camera->index];
}

int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * ttv::kNanosPerSecond + ts.tv_nsec;
}

// Aravis' fill-pattern callback, in the fake camera's thread, once per frame.
void Fill(ArvBuffer* buffer, void* data, guint32 exposure_us, guint32, ArvPixelFormat format) {
  auto* camera = static_cast<Camera*>(data);
  if (buffer == nullptr) return;
  // The exposure ends now; Aravis' thread sends the frame after a delay of its own (a few
  // milliseconds: the camera's readout).
  const int64_t end_rt = ttv::NowRealtimeNs();
  const int64_t now_mono = MonotonicNs();
  const uint64_t index =
      static_cast<uint64_t>((end_rt + camera->period_ns / 2) / camera->period_ns) %
      camera->num_frames;
  if (camera->truth != nullptr) {
    std::fprintf(camera->truth, "%lld\n", static_cast<long long>(end_rt));
    std::fflush(camera->truth);
  }
  if (index != camera->cached_index || format != camera->cached_format) {
    camera->cached = Convert(Render(camera, index), format);
    camera->cached_index = index;
    camera->cached_format = format;
  }
  guint32 width = 0, height = 0, x0 = 0, y0 = 0;
  arv_fake_camera_read_register(camera->fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, &width);
  arv_fake_camera_read_register(camera->fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, &height);
  arv_fake_camera_read_register(camera->fake, ARV_FAKE_CAMERA_REGISTER_X_OFFSET, &x0);
  arv_fake_camera_read_register(camera->fake, ARV_FAKE_CAMERA_REGISTER_Y_OFFSET, &y0);
  // Aravis 0.8.26 answers the buffer's received size (0 here, before sending) with its data:
  // the allocation is the fake camera's payload, as its stream thread sized it.
  size_t size = 0;
  auto* out = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
  if (out == nullptr) return;
  if (size == 0) size = arv_fake_camera_get_payload(camera->fake);
  const size_t bytes = ARV_PIXEL_FORMAT_BIT_PER_PIXEL(format) / 8;
  std::memset(out, 0, size);
  const cv::Mat& image = camera->cached;
  if (!image.empty() && bytes == image.elemSize()) {
    for (guint32 y = 0; y < height && y + y0 < static_cast<guint32>(image.rows); ++y) {
      const size_t row = static_cast<size_t>(y) * width * bytes;
      if (row + width * bytes > size) break;
      const guint32 n =
          std::min<guint32>(width, x0 < static_cast<guint32>(image.cols) ? image.cols - x0 : 0);
      std::memcpy(out + row, image.ptr<uint8_t>(static_cast<int>(y + y0)) + x0 * bytes, n * bytes);
    }
  }
  // Start of exposure on the camera's clock.
  const double camera_clock = static_cast<double>(now_mono - camera->mono_epoch_ns) *
                                  (1.0 + camera->args.drift_ppm * 1e-6) +
                              camera->args.clock_offset_s * 1e9;
  const int64_t start =
      static_cast<int64_t>(camera_clock) - static_cast<int64_t>(exposure_us) * 1000;
  arv_buffer_set_timestamp(buffer, static_cast<guint64>(std::max<int64_t>(1, start)));
  ++camera->served;
}

int Main(int argc, char** argv) {
  Args args = Parse(argc, argv);
  ttv::Result<ttv::sim::SimulatorOptions> options = ttv::sim::LoadScenario(args.scenario);
  if (!options.ok()) Usage(options.status().ToString());
  options->rig.image_width = args.width;
  options->rig.image_height = args.height;
  options->rig.frame_rate = args.fps;
  options->drop_probability = 0.0;
  options->render.bayer = args.pixel_format == "BayerRG8";
  if (args.seed >= 0) options->scene.seed = static_cast<uint64_t>(args.seed);
  ttv::Result<std::unique_ptr<ttv::sim::Simulator>> simulator =
      ttv::sim::Simulator::Create(*options);
  if (!simulator.ok()) Usage(simulator.status().ToString());

  if (!args.write_rig.empty()) {
    ttv::Rig rig = (*simulator)->rig();
    for (ttv::RigCamera& camera : rig.cameras) {
      camera.pixel_format = RigFormat(args.pixel_format);
      camera.source.clear();
    }
    const ttv::Status written = ttv::WriteRig(rig, args.write_rig);
    if (!written.ok()) {
      std::cerr << "fake_gige_camera: " << written.ToString() << "\n";
      return 1;
    }
    return 0;
  }

  auto camera = std::make_unique<Camera>();
  camera->args = args;
  camera->simulator = std::move(simulator).value();
  const ttv::Rig& rig = camera->simulator->rig();
  const ttv::RigCamera* rig_camera = rig.Find(args.camera);
  if (rig_camera == nullptr) Usage("--camera: the rig has no camera " + args.camera);
  camera->index = static_cast<size_t>(rig_camera - rig.cameras.data());
  camera->period_ns = ttv::SecondsToNanos(1.0 / args.fps);
  camera->num_frames = std::max<uint64_t>(1, camera->simulator->num_frames());
  if (args.frames > 0) {
    camera->num_frames = static_cast<uint64_t>(args.frames);
    for (int i = 0; i < args.frames; ++i) {
      camera->frames.push_back(
          camera->simulator->Render(static_cast<uint64_t>(i)).images[camera->index]);
    }
  }
  camera->mono_epoch_ns = MonotonicNs();
  if (!args.truth.empty()) {
    camera->truth = std::fopen(args.truth.c_str(), "w");
    if (camera->truth == nullptr) Usage("--truth: cannot write " + args.truth);
  }

  // Aravis' threads inherit this mask: the signals reach sigwait below only.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  in_addr parsed{};
  if (inet_pton(AF_INET, args.address.c_str(), &parsed) == 1 &&
      (ntohl(parsed.s_addr) >> 24) == 127) {
    std::lock_guard<std::mutex> lock(alias_mutex);
    alias_address = args.address;
  }
  ArvGvFakeCamera* gv = arv_gv_fake_camera_new(args.address.c_str(), args.serial.c_str());
  if (gv == nullptr || !arv_gv_fake_camera_is_running(gv)) {
    std::cerr << "fake_gige_camera: cannot serve on " << args.address
              << " (is another camera using its port 3956?)\n";
    return 1;
  }
  camera->fake = arv_gv_fake_camera_get_fake_camera(gv);
  ArvFakeCamera* fake = camera->fake;
  const guint32 pixel_format = args.pixel_format == "Mono8"      ? ARV_PIXEL_FORMAT_MONO_8
                               : args.pixel_format == "BayerRG8" ? ARV_PIXEL_FORMAT_BAYER_RG_8
                                                                 : ARV_PIXEL_FORMAT_RGB_8_PACKED;
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_WIDTH, args.width);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_SENSOR_HEIGHT, args.height);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, args.width);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, args.height);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT, pixel_format);
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US,
                                 static_cast<guint32>(std::lround(1e6 / args.fps)));
  arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_EXPOSURE_TIME_US,
                                 static_cast<guint32>(std::lround(rig_camera->exposure_s * 1e6)));
  arv_fake_camera_set_trigger_frequency(fake, args.fps);  // the "hardware" trigger of Line0
  arv_fake_camera_set_fill_pattern(fake, &Fill, camera.get());

  std::cout << "ready " << args.address << " " << args.serial << " " << args.camera << " "
            << args.width << "x" << args.height << " " << args.pixel_format << " " << args.fps
            << " Hz" << std::endl;

  // Faults from stdin (the header). The thread ends at EOF; it is left running at exit.
  std::thread([gv, fake, width = args.width, height = args.height] {
    std::string line;
    while (std::getline(std::cin, line)) {
      std::istringstream in(line);
      std::string command;
      in >> command;
      bool known = true;
      if (command == "loss") {
        double ratio = 0.0;
        in >> ratio;
        g_object_set(gv, "gvsp-lost-ratio", std::clamp(ratio, 0.0, 1.0), nullptr);
      } else if (command == "size") {
        unsigned w = 0, h = 0;
        char x = 0;
        in >> w >> x >> h;
        known = w > 0 && h > 0 && x == 'x';
        if (known) {
          arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, w);
          arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, h);
        }
      } else if (command == "restore") {
        g_object_set(gv, "gvsp-lost-ratio", 0.0, nullptr);
        arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, width);
        arv_fake_camera_write_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, height);
      } else {
        known = false;
      }
      std::cout << (known ? "ok " : "unknown ") << line << std::endl;
    }
  }).detach();

  int signal = 0;
  sigwait(&signals, &signal);
  arv_fake_camera_set_fill_pattern(fake, nullptr, nullptr);
  g_object_unref(gv);
  std::cerr << "fake_gige_camera: " << args.serial << " served " << camera->served << " frames\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return Main(argc, argv); }
