// Dataset files: rig.yaml with frames.csv (capture/dataset.h), truth.jsonl, results JSONL
// (eval), the recorded flights of `predict --flights` (index.json and a flight CSV), and
// OpenCV's stereo_calib output (`ttvision rig import`).
#include <filesystem>
#include <opencv2/core/mat.hpp>

#include "ball/flight_set.h"
#include "capture/dataset.h"
#include "core/rig.h"
#include "eval/results.h"
#include "eval/truth.h"
#include "fuzz_target.h"

using namespace ttv;

namespace {

// A valid two-camera rig for the parsers that need one (frames.csv, truth.jsonl).
const std::string& RigYaml() {
  static const std::string yaml = R"(%YAML:1.0
---
frame_rate: 150
cameras:
   - name: cam0
     source: "cam0/%06d.png"
     image_width: 160
     image_height: 128
     camera_matrix: !!opencv-matrix {rows: 3, cols: 3, dt: d, data: [200, 0, 79.5, 0, 200, 63.5, 0, 0, 1]}
     distortion_coefficients: !!opencv-matrix {rows: 1, cols: 5, dt: d, data: [0, 0, 0, 0, 0]}
     rotation: !!opencv-matrix {rows: 3, cols: 3, dt: d, data: [0, 1, 0, 0, 0, -1, -1, 0, 0]}
     translation: !!opencv-matrix {rows: 3, cols: 1, dt: d, data: [0.2, 0.5, 4.37]}
   - name: cam1
     source: "cam1/%06d.png"
     image_width: 160
     image_height: 128
     camera_matrix: !!opencv-matrix {rows: 3, cols: 3, dt: d, data: [200, 0, 79.5, 0, 200, 63.5, 0, 0, 1]}
     distortion_coefficients: !!opencv-matrix {rows: 1, cols: 5, dt: d, data: [0, 0, 0, 0, 0]}
     rotation: !!opencv-matrix {rows: 3, cols: 3, dt: d, data: [0, 1, 0, 0, 0, -1, -1, 0, 0]}
     translation: !!opencv-matrix {rows: 3, cols: 1, dt: d, data: [-0.2, 0.5, 4.37]}
)";
  return yaml;
}

}  // namespace

TTV_FUZZ_TARGET(dataset) {
  // rig.yaml --8<-- frames.csv
  const std::vector<std::string> parts = fuzz::SplitInput(data, size, 2);
  const std::string dir = fuzz::ScratchDir() + "/dataset";
  std::filesystem::remove_all(dir);
  fuzz::WriteScratch("dataset/rig.yaml", parts[0].empty() ? RigYaml() : parts[0]);
  fuzz::WriteScratch("dataset/frames.csv", parts[1]);
  Result<Dataset> dataset = Dataset::Open(dir);
  TTV_FUZZ_CHECK(dataset.ok() || !dataset.status().message().empty());
  if (dataset.ok()) {
    // Every frame names an image per camera; loading one that is missing is an error, not a crash.
    for (size_t i = 0; i < dataset->frames().size() && i < 2; ++i) {
      std::vector<cv::Mat> images;
      const Status loaded = dataset->Load(i, &images);
      TTV_FUZZ_CHECK(loaded.ok() || !loaded.message().empty());
    }
  }
  return 0;
}

TTV_FUZZ_TARGET(truth_jsonl) {
  static const Result<Rig> rig = ParseRig(RigYaml(), "rig.yaml");
  TTV_FUZZ_CHECK(rig.ok());
  const Result<std::vector<TruthFrame>> frames =
      ParseTruthFrames(fuzz::AsText(data, size), "truth.jsonl", *rig);
  TTV_FUZZ_CHECK(frames.ok() || !frames.status().message().empty());
  return 0;
}

TTV_FUZZ_TARGET(results_jsonl) {
  std::vector<PredictionRecord> predictions;
  std::vector<BounceRecord> bounces;
  const Result<std::vector<ResultRecord>> results =
      ParseResults(fuzz::AsText(data, size), "results.jsonl", &predictions, &bounces);
  TTV_FUZZ_CHECK(results.ok() || !results.status().message().empty());
  return 0;
}

TTV_FUZZ_TARGET(flight_set) {
  // index.json --8<-- flight CSV (the index's flights are all read from that one CSV)
  const std::vector<std::string> parts = fuzz::SplitInput(data, size, 2);
  const std::string dir = fuzz::ScratchDir() + "/flights";
  std::filesystem::remove_all(dir);
  fuzz::WriteScratch("flights/index.json", parts[0]);
  for (const char* name : {"a.csv", "spindoe_000.csv", "flight0.csv"}) {
    fuzz::WriteScratch(std::string("flights/") + name, parts[1]);
  }
  const Result<std::vector<ball::RecordedFlight>> flights = ball::ReadFlightSet(dir);
  TTV_FUZZ_CHECK(flights.ok() || !flights.status().message().empty());
  if (flights.ok()) {
    for (const ball::RecordedFlight& flight : *flights) {
      TTV_FUZZ_CHECK(flight.t.size() == flight.position.size());
      for (size_t i = 1; i < flight.t.size(); ++i) TTV_FUZZ_CHECK(flight.t[i] >= flight.t[i - 1]);
    }
  }
  const Result<ball::RecordedFlight> one =
      ball::ReadFlightCsv(fuzz::WriteScratch("one.csv", parts[1]));
  TTV_FUZZ_CHECK(one.ok() || !one.status().message().empty());
  return 0;
}

TTV_FUZZ_TARGET(stereo_calib) {
  // intrinsics.yml --8<-- extrinsics.yml (OpenCV FileStorage YAML or XML)
  const std::vector<std::string> parts = fuzz::SplitInput(data, size, 2);
  StereoCalibImportOptions options;
  options.image_width = 640;
  options.image_height = 480;
  const Result<Rig> rig = ImportStereoCalib(fuzz::WriteScratch("intrinsics.yml", parts[0]),
                                            fuzz::WriteScratch("extrinsics.yml", parts[1]), options);
  TTV_FUZZ_CHECK(rig.ok() || !rig.status().message().empty());
  if (rig.ok()) TTV_FUZZ_CHECK(rig->Check().ok());
  return 0;
}
