// ClientFlow against a simulated client: a pipe (socket buffers and the client's library) that
// the client empties at its own rate, answering each ping when it reaches it. Time is simulated
// in 1 ms steps, so the properties hold on any machine.
#include "net/flow_control.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <deque>

namespace ttv::net {
namespace {

constexpr int64_t kMs = 1'000'000;

struct Outcome {
  double max_lag_s = 0.0;          // of the messages read after the first 5 s
  double read_bytes_per_s = 0.0;   // over the whole run
  int admitted = 0, held = 0;
};

// The server offers a `message_bytes` stream message every `period_ms` and pings every 100 ms;
// the client reads `client_bytes_per_s` (answering only the newest ping it has reached when
// `newest_only`), or nothing between `stall_from_s` and `stall_to_s`.
Outcome Simulate(double max_lag_s, double client_bytes_per_s, double seconds, size_t message_bytes = 200,
             int period_ms = 4, bool newest_only = false, double stall_from_s = -1, double stall_to_s = -1) {
  struct Piece {
    int64_t written_ns;
    size_t bytes;     // 0: a ping
    uint64_t ping = 0;
  };
  ClientFlow flow(max_lag_s);
  std::deque<Piece> pipe;
  Outcome run;
  double budget = 0.0;
  uint64_t read_total = 0, pings = 0;
  const int64_t end_ns = static_cast<int64_t>(seconds * 1e9);
  for (int64_t now = 0; now < end_ns; now += kMs) {
    if (now % (period_ms * kMs) == 0) {
      if (flow.Admit(0, now)) {
        flow.Written(message_bytes);
        pipe.push_back({now, message_bytes});
        ++run.admitted;
      } else {
        ++run.held;
      }
    }
    if (now % (100 * kMs) == 0 && flow.CanPing()) {
      flow.PingSent(++pings, now);
      pipe.push_back({now, 0, pings});
    }
    const double t = static_cast<double>(now) * 1e-9;
    if (t >= stall_from_s && t < stall_to_s) continue;
    budget += client_bytes_per_s * 1e-3;
    uint64_t newest_ping = 0;
    while (!pipe.empty() && (pipe.front().bytes == 0 || budget >= static_cast<double>(pipe.front().bytes))) {
      const Piece piece = pipe.front();
      pipe.pop_front();
      if (piece.bytes == 0) {
        if (!newest_only) flow.Pong(piece.ping, now);
        newest_ping = piece.ping;
        continue;
      }
      budget -= static_cast<double>(piece.bytes);
      read_total += piece.bytes;
      if (t >= 5.0) run.max_lag_s = std::max(run.max_lag_s, static_cast<double>(now - piece.written_ns) * 1e-9);
    }
    if (newest_only && newest_ping != 0) flow.Pong(newest_ping, now);
    if (pipe.empty()) budget = std::min(budget, 0.0);  // an idle reader saves nothing up
  }
  run.read_bytes_per_s = static_cast<double>(read_total) / seconds;
  return run;
}

TEST(ClientFlow, AFastClientIsNeverHeldBack) {
  const Outcome run = Simulate(2.0, 10e6, 20.0);  // 50 kB/s offered, 10 MB/s read
  EXPECT_EQ(run.held, 0);
  EXPECT_LT(run.max_lag_s, 0.01);
}

TEST(ClientFlow, ASlowReadersLagStaysNearTheLimitAndItGetsItsRate) {
  // 50 kB/s offered, 9 kB/s read (a sixth): unlimited, the lag would grow 5 s every 6 s.
  for (const bool newest_only : {false, true}) {
    SCOPED_TRACE(newest_only ? "answers the newest ping only" : "answers every ping");
    const Outcome run = Simulate(2.0, 9000.0, 60.0, 200, 4, newest_only);
    EXPECT_GT(run.held, 0);
    EXPECT_LE(run.max_lag_s, 2.0);
    EXPECT_GT(run.read_bytes_per_s, 0.8 * 9000.0);  // held back, not starved
  }
}

TEST(ClientFlow, AReaderThatStopsIsHeldAfterTheLimitAndGetsTheStreamAgainWhenItResumes) {
  // The client stops reading at 10 s for 5 s; the stream is held from about 12 s.
  ClientFlow flow(2.0);
  flow.PingSent(1, 10'000 * kMs);
  EXPECT_TRUE(flow.Admit(0, 11'900 * kMs));
  EXPECT_FALSE(flow.Admit(0, 12'100 * kMs));
  EXPECT_TRUE(flow.Pong(1, 15'000 * kMs));
  EXPECT_TRUE(flow.Admit(0, 15'000 * kMs));
  EXPECT_FALSE(flow.Pong(1, 15'001 * kMs));  // answered already
  EXPECT_FALSE(flow.Pong(7, 15'001 * kMs));  // never sent

  const Outcome run = Simulate(2.0, 1e6, 30.0, 200, 4, false, 10.0, 15.0);
  EXPECT_GT(run.held, 0);
  EXPECT_LE(run.max_lag_s, 5.0 + 0.2);  // what was sent before the hold waited out the stall
  EXPECT_GT(run.read_bytes_per_s, 0.8 * 50000.0 * 25.0 / 30.0);
}

TEST(ClientFlow, AClientThatGotFasterIsNotHeldToItsOldRate) {
  ClientFlow flow(2.0);
  // Busy: 10 kB read in each 100 ms between answers, every ping already waiting.
  int64_t now = 0;
  uint64_t id = 0;
  for (int k = 0; k < 5; ++k) flow.PingSent(++id, now), flow.Written(10'000);
  for (uint64_t answered = 1; answered <= 4; ++answered) flow.Pong(answered, now += 100 * kMs);
  EXPECT_NEAR(flow.read_rate_bps(), 100e3, 1e3);
  // From now on it answers at once.
  flow.Pong(5, now += 100 * kMs);
  for (int k = 0; k < 100; ++k) {
    flow.PingSent(++id, now += 100 * kMs);
    flow.Written(1000);
    flow.Pong(id, now + kMs);
  }
  EXPECT_EQ(flow.read_rate_bps(), 0.0);  // no limit any more
}

}  // namespace
}  // namespace ttv::net
