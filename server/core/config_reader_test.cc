#include "core/config_reader.h"

#include <gtest/gtest.h>

namespace ttv {
namespace {

struct ServerOptions {
  std::string host = "0.0.0.0";
  int port = 8080;
  double rate = 1.5;
  bool verbose = false;
  std::vector<double> plane = {1.0};
  enum class Mode { kA, kB } mode = Mode::kA;

  Status Check() const {
    TTV_OPTION_GE(port, 1);
    TTV_OPTION_LE(port, 65535);
    return Status::Ok();
  }
};

Status Load(const std::string& text, ServerOptions* options) {
  Result<ConfigReader> reader = ConfigReader::FromString(text, "test.yaml");
  if (!reader.ok()) return reader.status();
  ConfigSection server = reader->Root().Section("server");
  server.Get("host", &options->host);
  server.Get("port", &options->port);
  server.Get("rate", &options->rate);
  server.Get("verbose", &options->verbose);
  server.Get("plane", &options->plane);
  server.GetEnum("mode", {{"a", ServerOptions::Mode::kA}, {"b", ServerOptions::Mode::kB}},
                 &options->mode);
  server.Check(options->Check());
  return reader->Finish();
}

TEST(ConfigReader, ReadsValuesAndKeepsDefaults) {
  ServerOptions options;
  const Status status = Load("server:\n  port: 9000\n  verbose: true\n  plane: [1.2, 3]\n  mode: b\n",
                             &options);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_EQ(options.port, 9000);
  EXPECT_TRUE(options.verbose);
  EXPECT_EQ(options.host, "0.0.0.0");
  EXPECT_EQ(options.rate, 1.5);
  EXPECT_EQ(options.plane, (std::vector<double>{1.2, 3.0}));
  EXPECT_EQ(options.mode, ServerOptions::Mode::kB);
}

TEST(ConfigReader, EmptyFileIsAllDefaults) {
  ServerOptions options;
  EXPECT_TRUE(Load("", &options).ok());
  EXPECT_EQ(options.port, 8080);
}

TEST(ConfigReader, ErrorsNameFileLineKeyAndReason) {
  const struct {
    const char* text;
    const char* expected;
  } cases[] = {
      {"server:\n  port: eighty\n", "test.yaml:2: server.port: expected an integer, got \"eighty\""},
      {"server:\n  port: 70000\n", "test.yaml:2: server.port: must be <= 65535, got 70000"},
      {"server:\n  prot: 80\n", "test.yaml:2: server.prot: unknown key"},
      {"sever:\n  port: 80\n", "test.yaml:1: sever: unknown key"},
      {"server:\n  port: [80\n", "test.yaml:3: YAML syntax error"},
      {"server: 80\n", "test.yaml:1: server: expected a map, got \"80\""},
      {"server:\n  mode: c\n", "test.yaml:2: server.mode: unknown value \"c\" (a | b)"},
      {"server:\n  plane: [1, x]\n", "test.yaml:2: server.plane[1]: expected numbers, got \"x\""},
      {"server:\n  rate: .nan\n", "server.rate: expected a finite number"},
      {"server:\n  verbose: maybe\n", "server.verbose: expected true or false"},
      {"- 1\n- 2\n", "test.yaml: expected a map of settings at the top level"},
  };
  for (const auto& c : cases) {
    ServerOptions options;
    const Status status = Load(c.text, &options);
    ASSERT_FALSE(status.ok()) << c.text;
    EXPECT_NE(status.message().find(c.expected), std::string::npos)
        << "got: " << status.message() << "\nwant: " << c.expected;
    EXPECT_EQ(status.message().find('\n'), std::string::npos) << status.message();
  }
}

TEST(ConfigReader, ListsOfSections) {
  Result<ConfigReader> reader = ConfigReader::FromString(
      "cameras:\n  - name: a\n    gain: 2\n  - name: b\n    gian: 3\n", "list.yaml");
  ASSERT_TRUE(reader.ok());
  std::vector<ConfigSection> cameras = reader->Root().List("cameras");
  ASSERT_EQ(cameras.size(), 2u);
  for (ConfigSection& camera : cameras) {
    std::string name;
    double gain = 0.0;
    camera.Get("name", &name);
    camera.Get("gain", &gain);
  }
  const Status status = reader->Finish();
  EXPECT_NE(status.message().find("list.yaml:5: cameras[1].gian: unknown key"), std::string::npos)
      << status.message();
}

TEST(ConfigReader, MissingFile) {
  const Result<ConfigReader> reader = ConfigReader::FromFile("/nonexistent/ttvision.yaml");
  ASSERT_FALSE(reader.ok());
  EXPECT_NE(reader.status().message().find("/nonexistent/ttvision.yaml"), std::string::npos);
}

}  // namespace
}  // namespace ttv
