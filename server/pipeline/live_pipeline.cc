#include "pipeline/live_pipeline.h"

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ball/frame_clock.h"
#include "core/thread_priority.h"
#include "core/time.h"
#include "pipeline/messages.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {

Status LivePipelineOptions::Check() const {
  TTV_OPTION_GE(queue_frame_sets, 1);
  TTV_OPTION_GT(preview_rate_hz, 0.0);
  TTV_OPTION_GE(preview_width, 32);
  TTV_OPTION_GE(preview_quality, 1);
  TTV_OPTION_LE(preview_quality, 100);
  TTV_OPTION_GE(latency_window, 16);
  TTV_OPTION_GT(max_sync_spread_s, 0.0);
  return Status::Ok();
}

namespace {

// The latest `capacity` samples, for percentiles.
class SampleRing {
 public:
  explicit SampleRing(size_t capacity) : capacity_(capacity) {}
  void Add(double value) {
    if (values_.size() < capacity_) {
      values_.push_back(value);
    } else {
      values_[next_] = value;
      next_ = (next_ + 1) % capacity_;
    }
  }
  LatencyFigures Figures() const {
    LatencyFigures f;
    if (values_.empty()) return f;
    std::vector<double> sorted = values_;
    const auto at = [&](double q) {
      const size_t k = std::min(sorted.size() - 1, static_cast<size_t>(q * static_cast<double>(sorted.size())));
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k), sorted.end());
      return sorted[k];
    };
    f.p50_s = at(0.50);
    f.p99_s = at(0.99);
    return f;
  }

 private:
  size_t capacity_;
  size_t next_ = 0;
  std::vector<double> values_;
};

// A camera image as a small BGR JPEG.
bool EncodePreview(const cv::Mat& image, PixelFormat format, int width, int quality,
                   std::string* jpeg, int* out_width, int* out_height) {
  cv::Mat bgr;
  if (format == PixelFormat::kBayerRg8) {
    cv::cvtColor(image, bgr, cv::COLOR_BayerBG2BGR);  // OpenCV's BG is GenICam's RG
  } else if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = image;
  }
  const double scale = std::min(1.0, static_cast<double>(width) / bgr.cols);
  cv::Mat small;
  cv::resize(bgr, small, cv::Size(), scale, scale, cv::INTER_AREA);
  std::vector<uchar> buffer;
  if (!cv::imencode(".jpg", small, buffer, {cv::IMWRITE_JPEG_QUALITY, quality})) return false;
  jpeg->assign(reinterpret_cast<const char*>(buffer.data()), buffer.size());
  *out_width = small.cols;
  *out_height = small.rows;
  return true;
}

}  // namespace

struct LivePipeline::Impl {
  LivePipelineOptions options;
  Publisher* publisher = nullptr;
  FrameSource* source = nullptr;

  std::thread capture_thread;
  std::thread process_thread;
  std::atomic<bool> stopping{false};

  // Capture -> processing.
  std::mutex queue_mutex;
  std::condition_variable queue_ready;   // a set was queued, or stopping
  std::condition_variable queue_space;   // a set was taken (non-live sources wait for it)
  std::deque<SourceFrameSet> queue;
  bool source_ended = false;

  // Options and recorder, changed from other threads.
  mutable std::mutex control_mutex;
  std::mutex build_mutex;  // Reconfigure and SetCalibration: build and commit as one
  PipelineOptions pipeline_options;
  std::unique_ptr<Pipeline> ready;  // built by Start or Reconfigure, taken over at the next set
  bool rebuild = false;             // build afresh before the next set (a recording's start)
  std::optional<PipelineOptions> live_update;  // for the running stages (UpdateLive)
  std::shared_ptr<RecordingSink> recorder;
  std::optional<Rig> calibration;   // overrides the source's camera models by name
  std::function<void(const SourceFrameSet&)> frame_tap;

  // The source's rig with the calibration in use.
  Rig EffectiveRig() const {
    std::lock_guard<std::mutex> lock(control_mutex);
    return EffectiveRigLocked();
  }
  Rig EffectiveRigLocked() const {
    const Rig rig = source->rig();
    if (!calibration) return rig;
    Result<Rig> merged = MergeCalibration(rig, *calibration);
    if (!merged.ok()) {
      TTV_LOG(WARNING) << "calibration not used for the source's new rig: " << merged.status().ToString();
      return rig;
    }
    return *merged;
  }

  // Figures.
  mutable std::mutex stats_mutex;
  std::vector<std::optional<ball::LearntAppearance>> learnt;  // per rig camera (stats_mutex)
  std::vector<std::optional<racket::LearntRubberColour>> rubber;  // per rig camera (stats_mutex)
  std::optional<racket::LearntRacketShape> racket_shape;          // (stats_mutex)
  int64_t start_ns = NowMonotonicNs();
  uint64_t read = 0, processed = 0, dropped = 0, failed = 0;
  SampleRing latency{2048}, capture_latency{2048}, processing{2048};
  // Clock sync, per rig camera (stats_mutex).
  std::vector<ball::FrameClock> clocks;
  std::vector<SampleRing> sync_offsets;
  SampleRing sync_spread{2048};
  std::deque<int64_t> recent;  // monotonic instants of processed sets, last second

  PipelineOptions pipeline_options_copy() const {
    std::lock_guard<std::mutex> lock(control_mutex);
    return pipeline_options;
  }

  void CaptureLoop() {
    SourceFrameSet set;
    while (!stopping.load()) {
      const FrameSource::Next next = source->Read(100'000'000, &set);
      if (next == FrameSource::Next::kTimeout) continue;
      if (next == FrameSource::Next::kEnd) {
        std::lock_guard<std::mutex> lock(queue_mutex);
        source_ended = true;
        queue_ready.notify_all();
        TTV_LOG(INFO) << "source " << SourceTypeName(source->type()) << " ended";
        return;
      }
      std::unique_lock<std::mutex> lock(queue_mutex);
      {
        std::lock_guard<std::mutex> stats(stats_mutex);
        ++read;
      }
      if (source->live()) {
        while (queue.size() >= static_cast<size_t>(options.queue_frame_sets)) {
          queue.pop_front();
          std::lock_guard<std::mutex> stats(stats_mutex);
          ++dropped;
        }
      } else {
        queue_space.wait(lock, [&] {
          return stopping.load() || queue.size() < static_cast<size_t>(options.queue_frame_sets);
        });
        if (stopping.load()) return;
      }
      queue.push_back(std::move(set));
      set = SourceFrameSet();
      queue_ready.notify_one();
    }
  }

  void ProcessLoop() {
    std::unique_ptr<Pipeline> pipeline;
    Rig rig;
    std::vector<int64_t> last_preview_ns;
    while (true) {
      SourceFrameSet set;
      {
        std::unique_lock<std::mutex> lock(queue_mutex);
        queue_ready.wait(lock, [&] { return stopping.load() || !queue.empty() || source_ended; });
        if (stopping.load() || (queue.empty() && source_ended)) return;
        set = std::move(queue.front());
        queue.pop_front();
        queue_space.notify_one();
      }
      const int64_t start_mono = NowMonotonicNs();
      const int64_t newest_ns = *std::max_element(set.timestamps_ns.begin(), set.timestamps_ns.end());
      const double capture_s = NanosToSeconds(NowRealtimeNs() - newest_ns);

      std::shared_ptr<RecordingSink> recorder_now;
      std::unique_ptr<Pipeline> ready_now;
      bool rebuild_now = false;
      std::optional<PipelineOptions> update_now;
      std::function<void(const SourceFrameSet&)> tap_now;
      {
        std::lock_guard<std::mutex> lock(control_mutex);
        recorder_now = recorder;
        tap_now = frame_tap;
        ready_now = std::move(ready);
        rebuild_now = rebuild;
        rebuild = false;
        update_now = std::move(live_update);
        live_update.reset();
      }
      if (ready_now && !rebuild_now && set.images.size() == ready_now->rig().cameras.size()) {
        pipeline = std::move(ready_now);
        rig = pipeline->rig();
        last_preview_ns.assign(rig.cameras.size(), 0);
      } else if (!pipeline || ready_now || rebuild_now || set.images.size() != rig.cameras.size()) {
        rig = EffectiveRig();
        if (set.images.size() != rig.cameras.size()) {
          std::lock_guard<std::mutex> stats(stats_mutex);
          ++failed;
          continue;
        }
        Result<std::unique_ptr<Pipeline>> created = Pipeline::Create(pipeline_options_copy(), rig);
        if (!created.ok()) {
          TTV_LOG(ERROR) << "pipeline: " << created.status().ToString();
          std::lock_guard<std::mutex> stats(stats_mutex);
          ++failed;
          continue;
        }
        pipeline = std::move(created).value();
        last_preview_ns.assign(rig.cameras.size(), 0);
      }

      if (update_now && pipeline) {
        const Status updated = pipeline->UpdateLive(*update_now);
        if (!updated.ok()) TTV_LOG(ERROR) << "live options: " << updated.ToString();
      }
      if (tap_now) tap_now(set);
      PipelineInput input;
      input.frame = set.frame;
      input.timestamps_ns = set.timestamps_ns;
      for (const cv::Mat& image : set.images) input.images.push_back(&image);
      Result<PipelineResult> result = pipeline->Process(input);
      if (!result.ok()) {
        TTV_LOG(WARNING) << "frame set " << set.frame << ": " << result.status().ToString();
        std::lock_guard<std::mutex> stats(stats_mutex);
        ++failed;
        continue;
      }
      if (recorder_now) recorder_now->WriteFrameSet(set.frame, set.images, set.timestamps_ns, set.received_ns);

      std::vector<ttvision::v1::Envelope> envelopes;
      AppendEnvelopes(*result, rig, &envelopes);
      const bool previews = publisher->Wants("preview") || (recorder_now && recorder_now->wants_previews());
      const bool observations = publisher->Wants("observations");
      if (previews) AppendPreviews(set, rig, &last_preview_ns, &envelopes);
      const int64_t publish_ns = NowRealtimeNs();
      for (ttvision::v1::Envelope& e : envelopes) {
        e.set_publish_time_ns(static_cast<uint64_t>(publish_ns));
        auto shared = std::make_shared<const ttvision::v1::Envelope>(std::move(e));
        if (recorder_now) recorder_now->Write(shared);
        if (observations || shared->payload_case() != ttvision::v1::Envelope::kObservations) {
          publisher->Publish(std::move(shared));
        }
      }

      const int64_t end_mono = NowMonotonicNs();
      std::lock_guard<std::mutex> stats(stats_mutex);
      learnt.resize(rig.cameras.size());
      rubber.resize(rig.cameras.size());
      for (const CameraResult& c : result->cameras) {
        if (c.learnt && c.camera < learnt.size()) learnt[c.camera] = c.learnt;
        if (c.rubber && c.camera < rubber.size()) rubber[c.camera] = c.rubber;
      }
      if (result->racket_shape) racket_shape = result->racket_shape;
      AddSync(set.timestamps_ns);
      ++processed;
      if (newest_ns >= 0) {  // (a set with every camera dark has no instant)
        latency.Add(NanosToSeconds(publish_ns - newest_ns));
        capture_latency.Add(capture_s);
      }
      processing.Add(NanosToSeconds(end_mono - start_mono));
      recent.push_back(end_mono);
      while (!recent.empty() && recent.front() < end_mono - kNanosPerSecond) recent.pop_front();
    }
  }

  // Under stats_mutex.
  void AddSync(const std::vector<int64_t>& timestamps_ns) {
    const size_t n = timestamps_ns.size();
    if (clocks.size() != n) {
      clocks.assign(n, ball::FrameClock());
      sync_offsets.assign(n, SampleRing(static_cast<size_t>(options.latency_window)));
    }
    int valid = 0;
    int64_t lo = 0, hi = 0;
    for (size_t i = 0; i < n; ++i) {
      const int64_t t = timestamps_ns[i];
      if (t < 0) continue;
      clocks[i].Add(t);
      lo = valid ? std::min(lo, t) : t;
      hi = valid ? std::max(hi, t) : t;
      ++valid;
    }
    if (valid < 2) return;
    double sum = 0.0;  // of the stamps after the oldest, ns
    for (int64_t t : timestamps_ns) sum += t >= 0 ? static_cast<double>(t - lo) : 0.0;
    const double mean_after_lo = sum / valid;
    for (size_t i = 0; i < n; ++i) {
      if (timestamps_ns[i] < 0) continue;
      sync_offsets[i].Add(std::abs(static_cast<double>(timestamps_ns[i] - lo) - mean_after_lo) * 1e-9);
    }
    sync_spread.Add(NanosToSeconds(hi - lo));
  }

  void AppendPreviews(const SourceFrameSet& set, const Rig& rig, std::vector<int64_t>* last_ns,
                      std::vector<ttvision::v1::Envelope>* out) {
    const int64_t period_ns = SecondsToNanos(1.0 / options.preview_rate_hz);
    for (size_t i = 0; i < set.images.size(); ++i) {
      const cv::Mat& image = set.images[i];
      const int64_t t = set.timestamps_ns[i];
      // (t before the last: the host clock was stepped back; a preview goes out at once.)
      if (image.empty() || t < 0 || (t >= (*last_ns)[i] && t - (*last_ns)[i] < period_ns)) continue;
      (*last_ns)[i] = t;
      std::string jpeg;
      int w = 0, h = 0;
      if (!EncodePreview(image, rig.cameras[i].pixel_format, options.preview_width,
                         options.preview_quality, &jpeg, &w, &h)) {
        continue;
      }
      ttvision::v1::Envelope e;
      ttvision::v1::CameraImage* m = e.mutable_image();
      m->set_camera(rig.cameras[i].model.name);
      m->set_frame(set.frame);
      m->set_timestamp_ns(static_cast<uint64_t>(t));
      m->set_encoding(ttvision::v1::IMAGE_ENCODING_JPEG);
      m->set_data(std::move(jpeg));
      m->set_width(static_cast<uint32_t>(w));
      m->set_height(static_cast<uint32_t>(h));
      m->set_scale(static_cast<double>(w) / image.cols);
      out->push_back(std::move(e));
    }
  }
};

LivePipeline::LivePipeline(std::unique_ptr<Impl> impl, std::unique_ptr<FrameSource> source)
    : impl_(std::move(impl)), source_(std::move(source)) {}

Result<std::unique_ptr<LivePipeline>> LivePipeline::Start(const LivePipelineOptions& options,
                                                          const PipelineOptions& pipeline,
                                                          std::unique_ptr<FrameSource> source,
                                                          Publisher* publisher,
                                                          std::optional<Rig> calibration) {
  TTV_RETURN_IF_ERROR(options.Check());
  TTV_RETURN_IF_ERROR(pipeline.Check());
  TTV_CHECK(source != nullptr && publisher != nullptr);
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->publisher = publisher;
  impl->pipeline_options = pipeline;
  impl->latency = SampleRing(static_cast<size_t>(options.latency_window));
  impl->capture_latency = SampleRing(static_cast<size_t>(options.latency_window));
  impl->processing = SampleRing(static_cast<size_t>(options.latency_window));
  // Fail now, not in the frame loop; the processing thread takes this one over.
  impl->source = source.get();
  if (calibration) {
    Result<Rig> merged = MergeCalibration(source->rig(), *calibration);
    if (!merged.ok()) return merged.status().WithPrefix("calibration");
    impl->calibration = calibration;
  }
  Result<std::unique_ptr<Pipeline>> built = Pipeline::Create(pipeline, impl->EffectiveRig());
  if (!built.ok()) return built.status();
  impl->ready = std::move(built).value();
  std::unique_ptr<LivePipeline> live(new LivePipeline(std::move(impl), std::move(source)));
  Impl* p = live->impl_.get();
  p->capture_thread = std::thread([p] {
    SetCurrentThreadName("capture");
    if (p->options.nice != 0) (void)SetCurrentThreadNice(p->options.nice);
    p->CaptureLoop();
  });
  p->process_thread = std::thread([p] {
    SetCurrentThreadName("processing");
    // Threads made from here (OpenCV's pool for the cameras in parallel) inherit the level.
    if (p->options.nice != 0) (void)SetCurrentThreadNice(p->options.nice);
    p->ProcessLoop();
  });
  return live;
}

LivePipeline::~LivePipeline() { Stop(); }

void LivePipeline::Stop() {
  if (impl_->stopping.exchange(true)) return;
  source_->Stop();
  {
    std::lock_guard<std::mutex> lock(impl_->queue_mutex);
    impl_->queue_ready.notify_all();
    impl_->queue_space.notify_all();
  }
  if (impl_->capture_thread.joinable()) impl_->capture_thread.join();
  if (impl_->process_thread.joinable()) impl_->process_thread.join();
}

LiveStats LivePipeline::stats() const {
  LiveStats s;
  {
    std::lock_guard<std::mutex> lock(impl_->queue_mutex);
    s.source_ended = impl_->source_ended;
  }
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  const int64_t now = NowMonotonicNs();
  s.uptime_s = NanosToSeconds(now - impl_->start_ns);
  s.fps = static_cast<double>(std::count_if(impl_->recent.begin(), impl_->recent.end(),
                                            [&](int64_t t) { return t >= now - kNanosPerSecond; }));
  s.frame_sets_read = impl_->read;
  s.frame_sets_processed = impl_->processed;
  s.frame_sets_dropped = impl_->dropped;
  s.frame_sets_failed = impl_->failed;
  s.latency = impl_->latency.Figures();
  s.capture_latency = impl_->capture_latency.Figures();
  s.processing = impl_->processing.Figures();
  s.learnt = impl_->learnt;
  s.rubber = impl_->rubber;
  s.racket_shape = impl_->racket_shape;
  for (size_t i = 0; i < impl_->clocks.size(); ++i) {
    CameraSync sync;
    sync.offset = impl_->sync_offsets[i].Figures();
    sync.jitter_s = impl_->clocks[i].jitter_s();
    s.sync.push_back(sync);
  }
  s.sync_spread = impl_->sync_spread.Figures();
  s.clocks_in_sync = s.sync_spread.p99_s <= impl_->options.max_sync_spread_s;
  return s;
}

PipelineOptions LivePipeline::pipeline_options() const {
  std::lock_guard<std::mutex> lock(impl_->control_mutex);
  return impl_->pipeline_options;
}

Status LivePipeline::Reconfigure(const PipelineOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  std::lock_guard<std::mutex> building(impl_->build_mutex);
  Result<std::unique_ptr<Pipeline>> built = Pipeline::Create(options, impl_->EffectiveRig());
  if (!built.ok()) return built.status();
  std::lock_guard<std::mutex> lock(impl_->control_mutex);
  impl_->pipeline_options = options;
  impl_->ready = std::move(built).value();
  return Status::Ok();
}

Status LivePipeline::UpdateLive(const PipelineOptions& options) {
  std::lock_guard<std::mutex> building(impl_->build_mutex);
  PipelineOptions next = pipeline_options();
  CopyLiveOptions(options, &next);
  TTV_RETURN_IF_ERROR(next.Check());
  std::lock_guard<std::mutex> lock(impl_->control_mutex);
  impl_->pipeline_options = next;
  // A pipeline built but not taken over yet gets them too (it runs from the next set).
  if (impl_->ready) TTV_RETURN_IF_ERROR(impl_->ready->UpdateLive(next));
  impl_->live_update = next;
  return Status::Ok();
}

Rig LivePipeline::rig() const { return impl_->EffectiveRig(); }

Status LivePipeline::SetCalibration(std::optional<Rig> calibration) {
  std::lock_guard<std::mutex> building(impl_->build_mutex);
  Rig rig = source_->rig();
  if (calibration) {
    Result<Rig> merged = MergeCalibration(rig, *calibration);
    if (!merged.ok()) return merged.status();
    rig = std::move(merged).value();
  }
  Result<std::unique_ptr<Pipeline>> built = Pipeline::Create(pipeline_options(), rig);
  if (!built.ok()) return built.status();
  std::lock_guard<std::mutex> lock(impl_->control_mutex);
  impl_->calibration = std::move(calibration);
  impl_->ready = std::move(built).value();
  return Status::Ok();
}

void LivePipeline::SetFrameTap(std::function<void(const SourceFrameSet&)> tap) {
  std::lock_guard<std::mutex> lock(impl_->control_mutex);
  impl_->frame_tap = std::move(tap);
}

Result<Rig> MergeCalibration(const Rig& source_rig, const Rig& calibration) {
  Rig out = source_rig;
  int matched = 0;
  for (RigCamera& camera : out.cameras) {
    const RigCamera* c = calibration.Find(camera.model.name);
    if (!c) continue;
    if (c->model.image_width != camera.model.image_width || c->model.image_height != camera.model.image_height) {
      return Status::Invalid(StrCat(camera.model.name, " is calibrated for ", c->model.image_width, "x",
                                    c->model.image_height, " images but streams ", camera.model.image_width, "x",
                                    camera.model.image_height));
    }
    const std::string name = camera.model.name;
    camera.model = c->model;
    camera.model.name = name;
    ++matched;
  }
  if (matched == 0) return Status::Invalid("the calibration names none of the source's cameras");
  TTV_RETURN_IF_ERROR(out.Check());
  return out;
}

void LivePipeline::SetRecorder(std::shared_ptr<RecordingSink> recorder, bool restart_pipeline) {
  if (restart_pipeline) {
    // The fresh pipeline is built here, off the processing thread, and both take over at the
    // same frame set.
    std::lock_guard<std::mutex> building(impl_->build_mutex);
    Result<std::unique_ptr<Pipeline>> built = Pipeline::Create(pipeline_options(), impl_->EffectiveRig());
    std::lock_guard<std::mutex> lock(impl_->control_mutex);
    impl_->recorder = std::move(recorder);
    if (built.ok()) {
      impl_->ready = std::move(built).value();
      impl_->live_update.reset();  // built with the options in use
    } else {
      impl_->rebuild = true;
    }
    return;
  }
  std::lock_guard<std::mutex> lock(impl_->control_mutex);
  impl_->recorder = std::move(recorder);
}

}  // namespace ttv
