#include "capture/frame_source.h"

namespace ttv {

Status AravisCameraOptions::Check() const {
  if (name.empty()) return Status::BadField("name", "must name the rig camera this device feeds");
  const int ids = !address.empty() + !serial.empty() + !device_id.empty();
  if (ids != 1) {
    return Status::BadField("address", "give exactly one of address, serial and device_id");
  }
  TTV_OPTION_GE(exposure_s, 0.0);
  TTV_OPTION_LE(exposure_s, 1.0);
  TTV_OPTION_GE(frame_rate, 0.0);
  TTV_OPTION_LE(frame_rate, 1000.0);
  if (trigger != "free" && trigger != "software" && trigger != "line0") {
    return Status::BadField("trigger", StrCat("unknown value \"", trigger, "\" (free | software | line0)"));
  }
  TTV_OPTION_GE(packet_size, 576);
  TTV_OPTION_LE(packet_size, 16384);
  TTV_OPTION_GE(buffers, 2);
  TTV_OPTION_LE(buffers, 1024);
  TTV_OPTION_GE(roi_x, 0);
  TTV_OPTION_GE(roi_y, 0);
  TTV_OPTION_GE(roi_width, 0);
  TTV_OPTION_GE(roi_height, 0);
  TTV_OPTION_GE(binning, 1);
  TTV_OPTION_LE(binning, 8);
  return Status::Ok();
}

}  // namespace ttv
