#include "core/file_util.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "core/test_temp_dir.h"

namespace ttv {
namespace {

TEST(ResolveConfigPath, AnInstalledCopyIsFoundThroughTheEnvironment) {
  const std::filesystem::path dir = testing::ProcessTempDir("ttv-config") / "etc";
  std::filesystem::create_directories(dir / "scenarios");
  std::ofstream(dir / "scenarios" / "only_installed.yaml") << "type: rally\n";
  EXPECT_EQ(ResolveConfigPath("config/scenarios/only_installed.yaml"), "config/scenarios/only_installed.yaml");
  ASSERT_EQ(setenv("TTVISION_CONFIG_DIR", dir.c_str(), 1), 0);
  EXPECT_EQ(ResolveConfigPath("config/scenarios/only_installed.yaml"),
            (dir / "scenarios" / "only_installed.yaml").string());
  // Paths that do not start with config/ are left alone.
  EXPECT_EQ(ResolveConfigPath("scenarios/only_installed.yaml"), "scenarios/only_installed.yaml");
  unsetenv("TTVISION_CONFIG_DIR");
}

}  // namespace
}  // namespace ttv
