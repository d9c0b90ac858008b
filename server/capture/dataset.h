// A dataset folder (CONTRACTS.md "Datasets"): rig.yaml, frames.csv and one image folder (or one
// video) per camera. Reading is sequential-friendly: videos are decoded in order.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/rig.h"
#include "core/status.h"

namespace cv {
class Mat;
}

namespace ttv {

struct DatasetFrame {
  uint64_t frame = 0;
  std::vector<int64_t> timestamps_ns;  // per rig camera; -1 where the camera dropped the frame
};

class Dataset {
 public:
  ~Dataset();
  Dataset(Dataset&&) noexcept;
  Dataset& operator=(Dataset&&) noexcept;

  // Reads rig.yaml and frames.csv (whose header must name the rig's cameras, in any order).
  // Errors name the file and line. Without require_frames_csv a folder with no frames.csv is
  // read too (videos and image folders from elsewhere): every camera has every frame, as many
  // as the shortest camera holds, stamped at the rig's frame rate from 0.
  static Result<Dataset> Open(const std::string& dir, bool require_frames_csv = true);
  // The same with the rig given (sources relative to `dir`), not read from rig.yaml.
  static Result<Dataset> FromRig(const std::string& dir, Rig rig, bool require_frames_csv = true);

  const std::string& dir() const { return dir_; }
  const Rig& rig() const { return rig_; }
  const std::vector<DatasetFrame>& frames() const { return frames_; }

  // The images of frames()[index], one per rig camera (empty where dropped), as stored: CV_8UC3
  // for bgr8, CV_8UC1 for mono8 and bayer_rg8 (a grey image of a bgr8 camera is expanded).
  // Fails, naming the file, when an image is missing, unreadable or of the wrong size.
  Status Load(size_t index, std::vector<cv::Mat>* images);

 private:
  Dataset() = default;
  struct Videos;
  std::string dir_;
  Rig rig_;
  std::vector<DatasetFrame> frames_;
  std::unique_ptr<Videos> videos_;
};

}  // namespace ttv
