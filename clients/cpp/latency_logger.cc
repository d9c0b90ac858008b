// Logs the latency of every stream message: receipt minus the server's publish_time_ns (the
// same host, or hosts whose clocks agree), and for ball, racket and prediction also receipt
// minus the frame's end of exposure. A line per message on a terminal (or with --verbose); at
// the end a JSON summary per kind: count, latency p50/p99/max in ms, seq gaps.
//
//   latency_logger [--url ws://127.0.0.1:8080/ws] [--topics ball,racket] [--seconds S]
//                  [--token T] [--require ball,stroke,...]
//
// --require: exit 0 as soon as every named payload kind has arrived, 1 if --seconds pass first.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ttvision/v1/envelope.pb.h"
#include "ttvision_client/client.h"

namespace {

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// The payload's own instant (end of exposure), where it has one.
int64_t PayloadTimestampNs(const ttvision::v1::Envelope& e) {
  switch (e.payload_case()) {
    case ttvision::v1::Envelope::kBall: return static_cast<int64_t>(e.ball().timestamp_ns());
    case ttvision::v1::Envelope::kRacket: return static_cast<int64_t>(e.racket().timestamp_ns());
    case ttvision::v1::Envelope::kPrediction: return static_cast<int64_t>(e.prediction().timestamp_ns());
    default: return 0;
  }
}

std::string KindOf(const ttvision::v1::Envelope& e) {
  const auto* field = e.GetDescriptor()->FindOneofByName("payload");
  const auto* set = e.GetReflection()->GetOneofFieldDescriptor(e, field);
  return set ? set->name() : "none";
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
}

int Usage(const char* why) {
  std::fprintf(stderr, "latency_logger: %s\nusage: latency_logger [--url ws://HOST:PORT/ws] [--topics a,b] "
                       "[--seconds S] [--token T] [--require kinds] [--verbose]\n", why);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  ttvision_client::Options options;
  double seconds = 10.0;
  bool verbose = isatty(STDOUT_FILENO);
  std::set<std::string> required;
  if (const char* token = std::getenv("TTVISION_TOKEN")) options.token = token;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--verbose") { verbose = true; continue; }
    if (!has_value) return Usage(("missing value for " + a).c_str());
    const std::string v = argv[++i];
    if (a == "--url") options.url = v;
    else if (a == "--topics") options.topics = Split(v);
    else if (a == "--seconds") seconds = std::atof(v.c_str());
    else if (a == "--token") options.token = v;
    else if (a == "--require") for (const std::string& k : Split(v)) required.insert(k);
    else return Usage(("unknown option " + a).c_str());
  }
  std::string host, port, target, error;
  if (!ttvision_client::ParseUrl(options.url, &host, &port, &target, &error)) return Usage(error.c_str());

  std::mutex mutex;
  std::map<std::string, std::vector<double>> publish_ms, exposure_ms;
  std::set<std::string> seen;
  std::atomic<bool> complete{false};
  ttvision_client::Client client(options);
  client.Start([&](const ttvision::v1::Envelope& e) {
    const int64_t now = ttvision_client::NowRealtimeNs();
    const std::string kind = KindOf(e);
    const double from_publish = (now - static_cast<int64_t>(e.publish_time_ns())) / 1e6;
    const int64_t exposure_ns = PayloadTimestampNs(e);
    std::lock_guard<std::mutex> lock(mutex);
    publish_ms[kind].push_back(from_publish);
    if (exposure_ns > 0) exposure_ms[kind].push_back((now - exposure_ns) / 1e6);
    seen.insert(kind);
    if (verbose) {
      if (exposure_ns > 0) {
        std::printf("%-12s seq %-8llu %7.3f ms after publication, %7.3f ms after exposure\n", kind.c_str(),
                    static_cast<unsigned long long>(e.seq()), from_publish, (now - exposure_ns) / 1e6);
      } else {
        std::printf("%-12s seq %-8llu %7.3f ms after publication\n", kind.c_str(),
                    static_cast<unsigned long long>(e.seq()), from_publish);
      }
    }
    if (!required.empty() &&
        std::all_of(required.begin(), required.end(), [&](const std::string& k) { return seen.count(k) > 0; })) {
      complete = true;
    }
  });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline && !complete) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  client.Stop();
  const ttvision_client::Stats stats = client.stats();

  std::lock_guard<std::mutex> lock(mutex);
  std::printf("{\"connects\": %llu, \"messages\": %llu, \"gaps\": %llu, \"last_error\": \"%s\", \"kinds\": {",
              static_cast<unsigned long long>(stats.connects), static_cast<unsigned long long>(stats.messages),
              static_cast<unsigned long long>(stats.gaps), stats.last_error.c_str());
  bool first = true;
  for (const auto& [kind, v] : publish_ms) {
    std::printf("%s\"%s\": {\"count\": %zu, \"publish_p50_ms\": %.3f, \"publish_p99_ms\": %.3f, \"publish_max_ms\": %.3f",
                first ? "" : ", ", kind.c_str(), v.size(), Percentile(v, 0.5), Percentile(v, 0.99),
                Percentile(v, 1.0));
    if (exposure_ms.count(kind)) {
      std::printf(", \"exposure_p50_ms\": %.3f, \"exposure_p99_ms\": %.3f", Percentile(exposure_ms[kind], 0.5),
                  Percentile(exposure_ms[kind], 0.99));
    }
    std::printf("}");
    first = false;
  }
  std::printf("}}\n");
  if (!required.empty() && !complete) {
    std::string missing;
    for (const std::string& k : required) {
      if (!seen.count(k)) missing += (missing.empty() ? "" : ",") + k;
    }
    std::fprintf(stderr, "latency_logger: not received in %.0f s: %s\n", seconds, missing.c_str());
    return 1;
  }
  return stats.connects > 0 ? 0 : 1;
}
