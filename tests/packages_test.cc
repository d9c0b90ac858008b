// The one package list (scripts/packages.txt) is what both scripts/setup.sh and the Docker
// image install: no second list may creep in.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

namespace {

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(Packages, ListIsWellFormed) {
  std::ifstream in("scripts/packages.txt");
  ASSERT_TRUE(in);
  std::set<std::string> kinds = {"build", "test", "run", "node", "npm", "npm-test"};
  std::set<std::string> seen;
  int packages = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string kind, name, extra;
    fields >> kind >> name;
    EXPECT_TRUE(kinds.count(kind)) << "unknown kind in: " << line;
    EXPECT_FALSE(name.empty()) << line;
    EXPECT_FALSE(fields >> extra) << "one package per line: " << line;
    EXPECT_TRUE(seen.insert(kind + " " + name).second) << "listed twice: " << line;
    ++packages;
  }
  EXPECT_GT(packages, 10);
}

TEST(Packages, SetupAndDockerReadTheSameList) {
  const std::string setup = Slurp("scripts/setup.sh");
  EXPECT_NE(setup.find("scripts/packages.txt"), std::string::npos);
  const std::string dockerfile = Slurp("docker/Dockerfile");
  EXPECT_NE(dockerfile.find("COPY scripts/packages.txt"), std::string::npos);
  // Every apt-get install in the Dockerfile takes its names from the list (through xargs).
  int installs = 0;
  for (size_t at = dockerfile.find("apt-get install"); at != std::string::npos;
       at = dockerfile.find("apt-get install", at + 1)) {
    const std::string line = dockerfile.substr(at, dockerfile.find('\n', at) - at);
    const size_t line_start = dockerfile.rfind('\n', at);
    EXPECT_NE(dockerfile.substr(line_start, at - line_start).find("xargs"), std::string::npos)
        << "apt-get install without the list: " << line;
    EXPECT_EQ(line.find("lib"), std::string::npos) << "a package named outside the list: " << line;
    ++installs;
  }
  EXPECT_EQ(installs, 2);  // build stage and runtime stage
  EXPECT_NE(dockerfile.find("$1 == \"build\""), std::string::npos);
  EXPECT_EQ(dockerfile.find("$1 == \"test\""), std::string::npos) << "test-only packages stay out of the image";
  EXPECT_NE(dockerfile.find("$1 == \"run\""), std::string::npos);
}

}  // namespace
