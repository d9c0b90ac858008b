// Per-client flow control of the WebSocket stream, from the client's answers to the server's
// pings. Not thread-safe; no sockets: the session calls it under its lock, a test with numbers.
//
// A pong comes back only once the client has read everything written before its ping (the ping
// travels in the stream's order), so each answer acknowledges a byte count, as a TCP ack does,
// but at the application: what waits in the socket buffers and the client library's own is
// counted too. From the answers:
// - the client's read rate, measured while it was busy the whole time (its answer to a ping
//   came after that ping was already waiting behind data), and
// - what is still unread: written minus acknowledged, plus what waits in the server's queue.
// A stream message is admitted while the unread bytes would take at most half of max_lag_s to
// read at that rate, and while no ping has waited for its answer longer than max_lag_s (a client
// that stopped reading). So a slow reader's lag stays about max_lag_s whatever its rate, where a
// bounded queue alone lets it grow to the socket buffers' size over the client's rate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>

namespace ttv::net {

class ClientFlow {
 public:
  explicit ClientFlow(double max_lag_s);

  // `bytes` of a message handed to the socket.
  void Written(size_t bytes) { written_ += bytes; }
  // Whether another ping may go out (a few dozen may wait for their answers at once).
  bool CanPing() const;
  // A ping `id` goes out now, after everything written so far.
  void PingSent(uint64_t id, int64_t now_ns);
  // The answer to ping `id` (older unanswered ones count as answered: a client may answer only
  // the newest). False when no such ping waits.
  bool Pong(uint64_t id, int64_t now_ns);
  // May a stream message go to the client now? `queued_bytes`: what waits in the server's queue.
  // A refusal is remembered (the message is held back).
  bool Admit(size_t queued_bytes, int64_t now_ns);
  // The same question without the remembering (for status).
  bool WouldAdmit(size_t queued_bytes, int64_t now_ns) const;

  // The client's read rate, bytes/s; 0 while it has never been seen busy (no limit).
  double read_rate_bps() const { return rate_bps_; }
  // The time the last answered ping took, seconds.
  double last_answer_s() const { return last_answer_s_; }
  // Written and not yet acknowledged, bytes.
  uint64_t unread_bytes() const { return written_ - acked_; }

 private:
  struct Ping {
    uint64_t id = 0;
    int64_t sent_ns = 0;
    uint64_t written = 0;  // bytes written before it
  };
  const double max_lag_s_;
  std::deque<Ping> pings_;  // unanswered, oldest first
  uint64_t written_ = 0;
  uint64_t acked_ = 0;
  int64_t last_answer_ns_ = 0;
  double last_answer_s_ = 0.0;
  double rate_bps_ = 0.0;
  uint64_t busy_bytes_ = 0;  // read while busy since the last rate sample
  int64_t busy_ns_ = 0;
  bool held_since_answer_ = false;
};

}  // namespace ttv::net
