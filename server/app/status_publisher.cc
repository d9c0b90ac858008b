#include "app/status_publisher.h"

#include <malloc.h>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "app/rest_body.h"
#include "core/thread_priority.h"
#include "core/time.h"
#include "net/hub.h"
#include "net/server.h"
#include "pipeline/live_pipeline.h"
#include "ttvision/v1/envelope.pb.h"

#ifndef TTV_VERSION
#define TTV_VERSION "0.0.0"
#endif

namespace ttv {
namespace {

constexpr uint32_t kSchemaVersion = 1;

ttvision::v1::CameraState ToProto(CameraState state) {
  switch (state) {
    case CameraState::kStarting: return ttvision::v1::CAMERA_STATE_STARTING;
    case CameraState::kStreaming: return ttvision::v1::CAMERA_STATE_STREAMING;
    case CameraState::kStalled: return ttvision::v1::CAMERA_STATE_STALLED;
    case CameraState::kDisconnected: return ttvision::v1::CAMERA_STATE_DISCONNECTED;
    case CameraState::kError: return ttvision::v1::CAMERA_STATE_ERROR;
  }
  return ttvision::v1::CAMERA_STATE_UNSPECIFIED;
}

}  // namespace

struct StatusPublisher::Impl {
  LivePipeline* live = nullptr;
  net::Hub* hub = nullptr;
  StatusSources sources;
  double interval_s = 1.0;
  int64_t start_ns = 0;
  int64_t start_mono_ns = NowMonotonicNs();
  int64_t last_trim_ns = NowMonotonicNs();

  std::thread thread;
  std::mutex mutex;
  std::condition_variable wake;
  bool stopping = false;
  bool woken = false;
  std::vector<std::string> rig_names;  // of the last server_info

  ttvision::v1::PipelineStatus Build() const {
    ttvision::v1::PipelineStatus s;
    const LiveStats stats = live->stats();
    const net::HubStats hub_stats = hub->stats();
    s.set_timestamp_ns(static_cast<uint64_t>(NowRealtimeNs()));
    s.set_uptime_s(NanosToSeconds(NowMonotonicNs() - start_mono_ns));
    s.set_source(std::string(SourceTypeName(live->source().type())));
    for (const CameraHealth& h : live->source().Health()) {
      ttvision::v1::CameraStatus* c = s.add_cameras();
      c->set_name(h.name);
      c->set_state(ToProto(h.state));
      c->set_fps(h.fps);
      c->set_frames(h.frames);
      c->set_frames_dropped(h.frames_dropped);
      c->set_frames_incomplete(h.frames_incomplete);
      c->set_latency_p50_s(stats.capture_latency.p50_s + stats.processing.p50_s);
      c->set_latency_p99_s(stats.capture_latency.p99_s + stats.processing.p99_s);
      c->set_last_timestamp_ns(h.last_timestamp_ns < 0 ? 0 : static_cast<uint64_t>(h.last_timestamp_ns));
      c->set_message(h.message);
      c->set_exposure_s(h.exposure_s);
      c->set_gain_db(h.gain_db);
    }
    for (int i = 0; i < s.cameras_size() && i < static_cast<int>(stats.sync.size()); ++i) {
      ttvision::v1::CameraStatus* c = s.mutable_cameras(i);
      c->set_sync_offset_p50_s(stats.sync[static_cast<size_t>(i)].offset.p50_s);
      c->set_sync_offset_p99_s(stats.sync[static_cast<size_t>(i)].offset.p99_s);
      c->set_timestamp_jitter_s(stats.sync[static_cast<size_t>(i)].jitter_s);
    }
    s.set_sync_spread_p99_s(stats.sync_spread.p99_s);
    s.set_clocks_in_sync(stats.clocks_in_sync);
    // What the stages learnt per rig camera, by camera name (the health list is in rig order).
    const Rig rig = live->source().rig();
    auto camera_status = [&](size_t i) -> ttvision::v1::CameraStatus* {
      if (i >= rig.cameras.size()) return nullptr;
      for (ttvision::v1::CameraStatus& c : *s.mutable_cameras()) {
        if (c.name() == rig.cameras[i].model.name) return &c;
      }
      return nullptr;
    };
    // The motion method's learnt ball.
    for (size_t i = 0; i < stats.learnt.size(); ++i) {
      if (ttvision::v1::CameraStatus* c = stats.learnt[i] ? camera_status(i) : nullptr) {
        const ball::LearntAppearance& l = *stats.learnt[i];
        ttvision::v1::LearntBallAppearance* m = c->mutable_learnt_ball();
        m->set_samples(static_cast<uint32_t>(std::max(0, l.samples)));
        m->set_width_px(l.width_px);
        m->set_contrast(l.contrast);
        m->set_luma(l.luma);
        m->set_cb(l.cb);
        m->set_cr(l.cr);
        m->set_exposure_fraction(l.exposure_fraction);
        m->set_step_px(l.step_px);
      }
    }
    // The racket detectors' learnt rubber colours, and the learnt rubber outline.
    for (size_t i = 0; i < stats.rubber.size(); ++i) {
      if (ttvision::v1::CameraStatus* c = stats.rubber[i] ? camera_status(i) : nullptr) {
        const racket::LearntRubberColour& l = *stats.rubber[i];
        ttvision::v1::LearntRubberColour* m = c->mutable_learnt_rubber();
        m->set_colour(std::string(racket::RubberColourName(l.colour)));
        m->set_hue_deg(l.hue_deg);
        m->set_confirmed(static_cast<uint64_t>(std::max<int64_t>(0, l.confirmed)));
      }
    }
    if (stats.racket_shape) {
      ttvision::v1::LearntRacketShape* m = s.mutable_racket_shape();
      m->set_semi_along_m(stats.racket_shape->semi_along_m);
      m->set_semi_across_m(stats.racket_shape->semi_across_m);
      m->set_poses(static_cast<uint64_t>(std::max<int64_t>(0, stats.racket_shape->poses)));
    }
    s.set_fps(stats.fps);
    s.set_latency_p50_s(stats.latency.p50_s);
    s.set_latency_p99_s(stats.latency.p99_s);
    s.set_frame_sets_processed(stats.frame_sets_processed);
    s.set_frame_sets_dropped(stats.frame_sets_dropped);
    s.set_clients(hub_stats.clients);
    s.set_messages_dropped(hub_stats.messages_dropped);
    s.set_clients_lagging(hub_stats.clients_lagging);
    const ClockSteps steps = HostClockSteps();
    ttvision::v1::HostClockStatus* clock = s.mutable_host_clock();
    clock->set_steps(steps.count);
    clock->set_last_step_s(NanosToSeconds(steps.last_step_ns));
    clock->set_last_step_time_ns(static_cast<uint64_t>(std::max<int64_t>(0, steps.last_step_at_ns)));
    net::NetCounters counters;
    if (sources.network && sources.network(&counters)) {
      ttvision::v1::NetworkStatus* n = s.mutable_network();
      n->set_connections(counters.connections);
      n->set_open_connections(counters.open_connections);
      n->set_refused(counters.refused);
      n->set_evicted(counters.evicted);
      n->set_http_requests(counters.http_requests);
      n->set_http_rejected(counters.http_rejected);
      n->set_read_timeouts(counters.read_timeouts);
      n->set_websocket_closed(counters.websocket_closed);
    }
    s.set_capture_latency_p50_s(stats.capture_latency.p50_s);
    s.set_capture_latency_p99_s(stats.capture_latency.p99_s);
    s.set_processing_p50_s(stats.processing.p50_s);
    s.set_processing_p99_s(stats.processing.p99_s);
    if (sources.calibration_id) s.set_calibration_id(sources.calibration_id());
    double rate = 0.0;
    if (sources.recording && sources.recording(&rate)) {
      s.set_recording(true);
      s.set_recording_write_rate_bps(rate);
    }
    std::string detail;
    const int activity = sources.activity ? sources.activity(&detail) : ttvision::v1::SERVER_ACTIVITY_SERVING;
    s.set_activity(static_cast<ttvision::v1::ServerActivity>(activity));
    s.set_activity_detail(detail);
    return s;
  }

  void SetServerInfo() {
    const Rig rig = live->source().rig();
    ttvision::v1::Envelope e;
    ttvision::v1::ServerInfo* info = e.mutable_server_info();
    info->set_schema_version(kSchemaVersion);
    info->set_server_version(TTV_VERSION);
    info->set_frame_rate(rig.frame_rate);
    info->set_source(std::string(SourceTypeName(live->source().type())));
    info->set_start_time_ns(static_cast<uint64_t>(start_ns));
    rig_names.clear();
    for (const RigCamera& c : rig.cameras) {
      ttvision::v1::CameraSummary* summary = info->add_cameras();
      summary->set_name(c.model.name);
      summary->set_role(std::string(CameraRoleName(c.role)));
      summary->set_image_width(static_cast<uint32_t>(c.model.image_width));
      summary->set_image_height(static_cast<uint32_t>(c.model.image_height));
      summary->set_frame_rate(rig.frame_rate);
      rig_names.push_back(c.model.name);
    }
    for (int t = 0; t < net::kTopicCount; ++t) {
      if (static_cast<net::Topic>(t) != net::Topic::kServerInfo) {
        info->add_topics(std::string(net::TopicName(static_cast<net::Topic>(t))));
      }
    }
    e.set_publish_time_ns(static_cast<uint64_t>(NowRealtimeNs()));
    auto body = std::make_shared<std::string>();
    e.SerializeToString(body.get());
    hub->SetServerInfo(std::move(body));
  }

  void PublishOnce() {
    auto e = std::make_shared<ttvision::v1::Envelope>();
    *e->mutable_status() = Build();
    e->set_publish_time_ns(static_cast<uint64_t>(NowRealtimeNs()));
    hub->Publish(e);
    // A new rig (another scenario) gets a new server_info for the clients that join.
    const Rig rig = live->source().rig();
    hub->SetRig(rig);  // the Foxglove side: re-advertised if the cameras changed, /tf and calibrations
    bool changed = rig.cameras.size() != rig_names.size();
    for (size_t i = 0; !changed && i < rig.cameras.size(); ++i) changed = rig.cameras[i].model.name != rig_names[i];
    if (changed) SetServerInfo();
    if (sources.on_status) sources.on_status(e);
  }

  // Hands the heap's free pages back to the system every 30 s. Recordings, calibration sessions
  // and scene switches allocate in bursts on threads of their own, and glibc keeps what they
  // freed in per-thread arenas: without this the RSS of a long-running server creeps up by the
  // size of those bursts although nothing leaks (the soak, tests/serve/soak_test.py).
  void TrimHeap() {
#if defined(__GLIBC__)
    const int64_t now = NowMonotonicNs();
    if (now - last_trim_ns < 30 * kNanosPerSecond) return;
    last_trim_ns = now;
    malloc_trim(0);
#endif
  }

  void Loop() {
    SetCurrentThreadName("status");
    using Clock = std::chrono::steady_clock;
    const auto interval = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(interval_s));
    Clock::time_point next = Clock::now() + interval;
    std::unique_lock<std::mutex> lock(mutex);
    while (!stopping) {
      // Every interval, or at once when woken (the activity changed).
      wake.wait_until(lock, next, [&] { return stopping || woken; });
      if (stopping) return;
      woken = false;
      lock.unlock();
      PublishOnce();
      TrimHeap();
      next = Clock::now() + interval;
      lock.lock();
    }
  }
};

StatusPublisher::StatusPublisher(LivePipeline* live, net::Hub* hub, StatusSources sources, double interval_s,
                                 int64_t start_ns)
    : impl_(std::make_unique<Impl>()) {
  impl_->live = live;
  impl_->hub = hub;
  impl_->sources = std::move(sources);
  impl_->interval_s = interval_s;
  impl_->start_ns = start_ns;
  impl_->SetServerInfo();
  hub->SetRig(live->source().rig());
  Impl* p = impl_.get();
  impl_->thread = std::thread([p] { p->Loop(); });
}

StatusPublisher::~StatusPublisher() { Stop(); }

void StatusPublisher::AddRoutes(net::Router* router) {
  Impl* impl = impl_.get();
  router->Add("GET", "/api/status", [impl](const net::HttpRequest&) {
    return net::HttpResponse::Json(200, ProtoJson(impl->Build()));
  });
}

ttvision::v1::PipelineStatus StatusPublisher::Build() const { return impl_->Build(); }

void StatusPublisher::Wake() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->woken = true;
  impl_->wake.notify_all();
}

void StatusPublisher::Stop() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (impl_->stopping) return;
    impl_->stopping = true;
    impl_->wake.notify_all();
  }
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace ttv
