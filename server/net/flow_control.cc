#include "net/flow_control.h"

#include <algorithm>

namespace ttv::net {
namespace {

constexpr size_t kMaxPings = 64;
// The unread bytes may take this share of max_lag_s to read: the rest is for what the estimate
// misses (the client library's queue, a rate that fell since it was measured).
constexpr double kTargetShare = 0.5;
// A read-rate sample covers at least this much busy time.
constexpr int64_t kSampleNs = 200'000'000;
// A fast answer (under a quarter of the target) to a ping behind data, while the client is not
// busy and nothing was held back since the answer before, raises the rate this much: a client that got faster is not
// held to its old rate. (Fast answers while it is held back say only that it read what it got.)
constexpr double kRelax = 1.1;
// A rate that allows this much unread is no limit at all.
constexpr double kUnlimitedBytes = 64.0 * 1024 * 1024;

}  // namespace

ClientFlow::ClientFlow(double max_lag_s) : max_lag_s_(max_lag_s) {}

bool ClientFlow::CanPing() const { return pings_.size() < kMaxPings; }

void ClientFlow::PingSent(uint64_t id, int64_t now_ns) { pings_.push_back({id, now_ns, written_}); }

bool ClientFlow::Pong(uint64_t id, int64_t now_ns) {
  const auto it = std::find_if(pings_.begin(), pings_.end(), [id](const Ping& p) { return p.id == id; });
  if (it == pings_.end()) return false;
  const Ping ping = *it;
  pings_.erase(pings_.begin(), it + 1);
  const uint64_t read = ping.written > acked_ ? ping.written - acked_ : 0;
  const double target_s = kTargetShare * max_lag_s_;
  last_answer_s_ = static_cast<double>(now_ns - ping.sent_ns) * 1e-9;
  // Busy: this ping was already waiting behind its data when the client answered the one before,
  // so from that answer to this one it read without a pause.
  const bool busy = last_answer_ns_ != 0 && ping.sent_ns <= last_answer_ns_ && read > 0;
  if (busy) {
    busy_bytes_ += read;
    busy_ns_ += now_ns - last_answer_ns_;
    if (busy_ns_ >= kSampleNs) {
      const double sample = static_cast<double>(busy_bytes_) / (static_cast<double>(busy_ns_) * 1e-9);
      rate_bps_ = rate_bps_ == 0.0 ? sample : 0.5 * (rate_bps_ + sample);
      busy_bytes_ = 0;
      busy_ns_ = 0;
    }
  } else {
    busy_bytes_ = 0;
    busy_ns_ = 0;
    if (rate_bps_ > 0.0 && read > 0 && !held_since_answer_ && last_answer_s_ < 0.25 * target_s) {
      rate_bps_ *= kRelax;
      if (rate_bps_ * target_s > kUnlimitedBytes) rate_bps_ = 0.0;
    }
  }
  acked_ = std::max(acked_, ping.written);
  last_answer_ns_ = now_ns;
  held_since_answer_ = false;
  return true;
}

bool ClientFlow::Admit(size_t queued_bytes, int64_t now_ns) {
  const bool admit = WouldAdmit(queued_bytes, now_ns);
  held_since_answer_ = held_since_answer_ || !admit;
  return admit;
}

bool ClientFlow::WouldAdmit(size_t queued_bytes, int64_t now_ns) const {
  const double target_s = kTargetShare * max_lag_s_;
  const double unread = static_cast<double>(written_ - acked_ + queued_bytes);
  if (!pings_.empty()) {
    const Ping& oldest = pings_.front();
    const double age_s = static_cast<double>(now_ns - oldest.sent_ns) * 1e-9;
    if (age_s > max_lag_s_) return false;  // stopped reading
    // It has been reading what was written before its oldest unanswered ping for age_s and has
    // not finished: its rate is below that, so the unread bytes take longer than this to read.
    // (A measured rate comes only an answer later; this holds a slow client back sooner.)
    const uint64_t before = oldest.written > acked_ ? oldest.written - acked_ : 0;
    if (before > 0 && age_s * unread / static_cast<double>(before) > target_s) return false;
  }
  return rate_bps_ == 0.0 || unread <= rate_bps_ * target_s;
}

}  // namespace ttv::net
