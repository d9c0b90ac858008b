#include "core/image_window.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace ttv {

void WindowBgr(const cv::Mat& image, bool bayer, const cv::Rect& window, cv::Mat* out) {
  if (bayer) {
    // BayerRG8 (R G / G B) is OpenCV's "BayerBG" (named from the second row).
    cv::cvtColor(image(window), *out, cv::COLOR_BayerBG2BGR);
  } else {
    *out = image(window);
  }
}

}  // namespace ttv
