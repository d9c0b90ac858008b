#include "app/app_config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace ttv {
namespace {

namespace fs = std::filesystem;

// Tests run from the project root (ttv_add_test sets the working directory).
TEST(AppConfig, ShippedConfigIsValidAndHoldsTheDefaults) {
  const Result<AppConfig> config = LoadAppConfig("config/ttvision.yaml");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  const AppConfig defaults;
  EXPECT_EQ(config->server.port, defaults.server.port);
  EXPECT_EQ(config->server.host, defaults.server.host);
  EXPECT_EQ(config->source.type, SourceType::kSim);
  EXPECT_EQ(config->source.rig, defaults.source.rig);
  EXPECT_EQ(config->log_level, LogLevel::kInfo);
  // The stroke models are named relative to the config file, so a copied config folder
  // (docker/Dockerfile's /etc/ttvision) finds its own.
  EXPECT_EQ(config->pipeline.stroke.model_path, "config/models/strokes_pose.bin");
  EXPECT_EQ(config->pipeline.stroke.gate_path, "config/models/strokes_gate.bin");
  EXPECT_TRUE(fs::exists(config->pipeline.stroke.model_path));
  EXPECT_TRUE(fs::exists(config->pipeline.stroke.gate_path));
}

// Each tests/fixtures/config/bad_*.yaml starts with "# expect: <message>".
TEST(AppConfig, MalformedConfigsGiveOneLineNamingFileKeyAndReason) {
  int checked = 0;
  for (const fs::directory_entry& entry : fs::directory_iterator("tests/fixtures/config")) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("bad_", 0) != 0) continue;
    std::ifstream in(entry.path());
    std::string first_line;
    std::getline(in, first_line);
    ASSERT_EQ(first_line.rfind("# expect: ", 0), 0u) << name;
    const std::string expected = first_line.substr(10);
    const Result<AppConfig> config = LoadAppConfig(entry.path().string());
    ASSERT_FALSE(config.ok()) << name;
    const std::string& message = config.status().message();
    EXPECT_NE(message.find(expected), std::string::npos)
        << name << "\n got: " << message << "\nwant: " << expected;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_EQ(message.rfind(entry.path().string(), 0), 0u) << "names the file: " << message;
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

TEST(AppConfig, ShowRedactsTheToken) {
  AppConfig config;
  config.server.token = "s3cret";
  const std::string text = FormatAppConfig(config);
  EXPECT_EQ(text.find("s3cret"), std::string::npos) << text;
  EXPECT_NE(text.find("<redacted>"), std::string::npos) << text;
}

}  // namespace
}  // namespace ttv
