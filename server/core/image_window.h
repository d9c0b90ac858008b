// A window of a camera image as 8-bit BGR: a view of a BGR image, or the window of a BayerRG8
// mosaic demosaiced (the window must have an even origin and size).
#pragma once

namespace cv {
class Mat;
template <typename T>
class Rect_;
using Rect = Rect_<int>;
}  // namespace cv

namespace ttv {

void WindowBgr(const cv::Mat& image, bool bayer, const cv::Rect& window, cv::Mat* out);

}  // namespace ttv
