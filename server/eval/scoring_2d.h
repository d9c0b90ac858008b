// 2D scoring of the per-camera ball marks against hand labels (`ttvision eval --labels`).
//
// Labels file (CSV, header `clip,frame_file,visible,u,v,radius_px`): frame_file is an image's
// path relative to the labels file; visible 1: the ball's centre (u right, v down, pixels, the
// top-left pixel's centre is (0, 0)); 0: no ball in view; -1: not scored. An image maps to a
// camera and a frame: the camera is `cam0` when the image lies in the scored folder itself (a
// one-camera folder, `process --camera-only`), else its folder's name (a dataset's
// `<camera>/NNNNNN.png`); the frame is the number its file name ends with.
//
// Rules (the same as the development data's score_2d.py): per scored frame, the marked ball
// (`is_ball`, as revised by later frames unless `causal`) within 3 / 6 px of the label is a
// hit; its error counts when within `fp_gate_px`; a mark farther than that, or on a frame
// without the ball, is a false positive. Per clip, per camera and overall.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"

namespace ttv {

struct Label2d {
  std::string clip, frame_file;
  int visible = -1;
  double u = 0.0, v = 0.0;
  std::string camera;  // resolved
  uint64_t frame = 0;  // resolved
  std::string image;   // resolved: the image file's path
};

// Reads the labels and resolves each image to (camera, frame) as the header says.
Result<std::vector<Label2d>> ReadLabels2d(const std::string& labels_path, const std::string& scored_dir);

struct Mark2d {
  double u = 0.0, v = 0.0, score = 0.0;
};
// camera -> frame -> the marked ball. From `process` results (JSON lines of Envelopes);
// revisions of later frames replace a frame's mark unless `causal`.
Result<std::map<std::string, std::map<uint64_t, Mark2d>>> ReadMarks2d(const std::string& results_path,
                                                                      bool causal);

struct Score2d {
  int scored_frames = 0, visible_frames = 0, absent_frames = 0, hit3 = 0, hit6 = 0;
  int false_positives = 0;
  std::vector<double> errors_px;  // of matched marks
};

struct Report2d {
  std::map<std::string, Score2d> clips, cameras;
  Score2d overall;
  double fp_gate_px = 10.0;
  bool causal = false;
};

Report2d Score2dMarks(const std::vector<Label2d>& labels,
                      const std::map<std::string, std::map<uint64_t, Mark2d>>& marks, double fp_gate_px,
                      bool causal);
std::string FormatReport2dJson(const Report2d& report);
// The marks of the labelled frames in score_2d.py's detections format
// (`clip,frame_file,u,v,score`).
std::string FormatDetectionsCsv(const std::vector<Label2d>& labels,
                                const std::map<std::string, std::map<uint64_t, Mark2d>>& marks);

}  // namespace ttv
