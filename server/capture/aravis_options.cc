// AravisCameraOptions::Check(): built with or without Aravis, so that a config file is checked the
// same everywhere.
#include <cctype>

#include "capture/frame_source.h"

namespace ttv {

Status AravisCameraOptions::Check() const {
  if (name.empty()) return Status::BadField("name", "must name the rig camera this device feeds");
  const int ids = !address.empty() + !serial.empty() + !device_id.empty();
  if (ids != 1) {
    return Status::BadField(ids == 0 || !address.empty() ? "address" : "serial",
                            "give exactly one of address, serial and device_id");
  }
  for (const char c : pixel_format) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') {
      return Status::BadField("pixel_format",
                              StrCat("expected a GenICam PixelFormat name (Mono8, BayerRG8, RGB8, "
                                     "BGR8, ...), got \"", pixel_format, "\""));
    }
  }
  TTV_OPTION_GE(exposure_s, 0.0);
  TTV_OPTION_LE(exposure_s, 1.0);
  TTV_OPTION_LE(gain_db, 100.0);
  TTV_OPTION_GE(frame_rate, 0.0);
  TTV_OPTION_LE(frame_rate, 1000.0);
  if (trigger != "free" && trigger != "software" && trigger != "line0") {
    return Status::BadField("trigger",
                            StrCat("unknown value \"", trigger, "\" (free | software | line0)"));
  }
  TTV_OPTION_GE(packet_size, 576);
  TTV_OPTION_LE(packet_size, 16384);
  TTV_OPTION_GE(buffers, 2);
  TTV_OPTION_LE(buffers, 1024);
  TTV_OPTION_GE(roi_x, 0);
  TTV_OPTION_GE(roi_y, 0);
  TTV_OPTION_GE(roi_width, 0);
  TTV_OPTION_GE(roi_height, 0);
  if (roi_width == 0 && roi_x != 0) {
    return Status::BadField("roi_x", "an offset needs roi_width (0 is the full width)");
  }
  if (roi_height == 0 && roi_y != 0) {
    return Status::BadField("roi_y", "an offset needs roi_height (0 is the full height)");
  }
  TTV_OPTION_GE(binning, 1);
  TTV_OPTION_LE(binning, 8);
  return Status::Ok();
}

}  // namespace ttv
