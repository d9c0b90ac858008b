// PNG pictures of an evaluation (`ttvision eval --plots DIR`). OpenCV stays out of this header.
#pragma once

#include <string>
#include <vector>

#include "core/status.h"
#include "eval/scoring.h"
#include "eval/scoring_2d.h"

namespace ttv {

// Writes into `dir` (created if missing), each file atomically:
//   stroke_confusion.png         the 5x5 stroke confusion matrix with counts and class names
//   ball_error.png               histogram of the ball's 3D error      (if it has samples)
//   racket_position_error.png    histogram of the racket's 3D error    (if it has samples)
//   racket_normal_error.png      histogram of the racket normal's error (if it has samples)
//   racket_error_by_speed.png    the racket's mean errors per true-speed bin (if any has samples)
// Histograms span the 99th percentile; rarer outliers are counted in the last bin.
// Returns the paths written, in that order.
Result<std::vector<std::string>> WritePlots(const EvalReport& report, const std::string& dir);
// Contact sheets of the 2D marks on the labelled images (`eval --labels ... --plots DIR`): per
// camera `marks_<camera>.png`, up to 48 tiles spread evenly over the scored frames that have a
// ball or a mark, each a 3x zoom of 64x44 px around the label (or the mark): the label as a
// green ring, the mark as a red cross (orange: a false positive), the frame and the error
// below. An image comes from the label's file or, where that is missing (an H.264 dataset),
// from the frame of `<dataset_dir>/<camera>.mkv`. Returns the paths written.
Result<std::vector<std::string>> WriteMarkSheets(const std::vector<Label2d>& labels,
                                                 const std::map<std::string, std::map<uint64_t, Mark2d>>& marks,
                                                 const std::string& dataset_dir, double fp_gate_px,
                                                 const std::string& dir);
// The 5x5 stroke confusion matrix alone (as stroke_confusion.png), e.g. for `strokes test`.
Status WriteConfusionPlot(const StrokeScore& strokes, const std::string& path);

}  // namespace ttv
