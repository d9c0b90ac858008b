// Configuration files: the server's config YAML (config/ttvision.yaml), rig.yaml, Kalibr's
// camchain.yaml, the tracker
// options of `predict --config` and the linear bounce file of `fit-bounce --out`.
#include "app/app_config.h"
#include "ball/flight_model.h"
#include "ball/tracker_config.h"
#include "core/kalibr.h"
#include "core/rig.h"
#include "fuzz_target.h"

using namespace ttv;

TTV_FUZZ_TARGET(app_config) {
  const std::string text(fuzz::AsText(data, size));
  const Result<AppConfig> config = LoadAppConfigFromText(text, "fuzz.yaml", fuzz::ScratchDir());
  TTV_FUZZ_CHECK(config.ok() || !config.status().message().empty());
  if (config.ok()) {
    // What loads is valid, and what it prints loads again.
    TTV_FUZZ_CHECK(config->server.Check().ok());
    const Result<AppConfig> again =
        LoadAppConfigFromText(FormatAppConfig(*config), "again.yaml", fuzz::ScratchDir());
    TTV_FUZZ_CHECK(again.ok());
  }
  return 0;
}

TTV_FUZZ_TARGET(rig_yaml) {
  const Result<Rig> rig = ParseRig(std::string(fuzz::AsText(data, size)), "rig.yaml");
  TTV_FUZZ_CHECK(rig.ok() || !rig.status().message().empty());
  if (rig.ok()) {
    TTV_FUZZ_CHECK(rig->Check().ok());
    const Result<Rig> again = ParseRig(FormatRig(*rig), "again.yaml");
    TTV_FUZZ_CHECK(again.ok());
    TTV_FUZZ_CHECK(again->cameras.size() == rig->cameras.size());
  }
  return 0;
}

TTV_FUZZ_TARGET(kalibr_camchain) {
  const Result<Rig> rig = ParseKalibrCamchain(std::string(fuzz::AsText(data, size)), "camchain.yaml");
  TTV_FUZZ_CHECK(rig.ok() || !rig.status().message().empty());
  if (rig.ok()) {
    // What reads is a valid rig; written back (k3 is 0: nothing to refit) it reads the same.
    TTV_FUZZ_CHECK(rig->Check().ok());
    const Result<std::string> text = FormatKalibrCamchain(*rig);
    TTV_FUZZ_CHECK(text.ok());
    const Result<Rig> again = ParseKalibrCamchain(*text, "again.yaml");
    TTV_FUZZ_CHECK(again.ok());
    TTV_FUZZ_CHECK(again->cameras.size() == rig->cameras.size());
    for (size_t i = 0; i < rig->cameras.size(); ++i) {
      TTV_FUZZ_CHECK(again->cameras[i].model.fx == rig->cameras[i].model.fx);
      TTV_FUZZ_CHECK(again->cameras[i].model.distortion == rig->cameras[i].model.distortion);
    }
  }
  return 0;
}

TTV_FUZZ_TARGET(tracker_options) {
  const std::vector<std::string> parts = fuzz::SplitInput(data, size, 2);
  const std::string options = fuzz::WriteScratch("tracker.yaml", parts[0]);
  const Result<ball::BallTrackerOptions> loaded = ball::LoadBallTrackerOptions(options);
  TTV_FUZZ_CHECK(loaded.ok() || !loaded.status().message().empty());
  if (loaded.ok()) TTV_FUZZ_CHECK(loaded->Check().ok());
  const std::string bounce = fuzz::WriteScratch("bounce.yaml", parts[1]);
  const auto linear = ball::ReadLinearBounceFile(bounce);
  TTV_FUZZ_CHECK(linear.ok() || !linear.status().message().empty());
  return 0;
}
