#include "eval/truth.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/enum_names.h"
#include "core/file_util.h"
#include "ttvision/v1/stroke.pb.h"

namespace ttv {
namespace {

using nlohmann::json;

constexpr auto kEventTypes = MakeEnumNames<TruthEventType>(
    {{TruthEventType::kBounce, "bounce"}, {TruthEventType::kNet, "net"}, {TruthEventType::kHit, "hit"}});

// Where a value came from, for one-line errors: "truth.jsonl:7: ball.position: reason".
struct Where {
  const std::string& name;
  int line;

  Status Fail(std::string_view key, std::string_view reason) const {
    return Status::Invalid(StrCat(name, ":", line, ": ", key, ": ", reason));
  }
};

std::string KeyOf(std::string_view parent, std::string_view key) {
  return parent.empty() ? std::string(key) : StrCat(parent, ".", key);
}

Status ParseInt64(const json& value, const Where& where, std::string_view key, int64_t* out) {
  if (value.is_number_unsigned()) {
    const auto v = value.get<uint64_t>();
    if (v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      return where.Fail(key, "out of range");
    }
    *out = static_cast<int64_t>(v);
    return Status::Ok();
  }
  if (value.is_number_integer()) {
    *out = value.get<int64_t>();
    return Status::Ok();
  }
  if (value.is_number_float()) {
    const double v = value.get<double>();
    if (!std::isfinite(v) || v != std::floor(v) || std::abs(v) > 9.2e18) {
      return where.Fail(key, StrCat("expected an integer, got ", value.dump()));
    }
    *out = static_cast<int64_t>(v);
    return Status::Ok();
  }
  if (value.is_string()) {
    const std::string& text = value.get_ref<const std::string&>();
    const char* end = text.data() + text.size();
    const auto [ptr, error] = std::from_chars(text.data(), end, *out);
    if (text.empty() || error != std::errc() || ptr != end) {
      return where.Fail(key, StrCat("expected an integer or a decimal string, got ", value.dump()));
    }
    return Status::Ok();
  }
  return where.Fail(key, StrCat("expected an integer or a decimal string, got ", value.dump()));
}

// `object[key]`, which must be present (nullptr otherwise, after setting `status`).
const json* Required(const json& object,
                     std::string_view key,
                     const Where& where,
                     std::string_view parent,
                     Status* status) {
  const auto it = object.find(key);
  if (it == object.end()) {
    *status = where.Fail(KeyOf(parent, key), "missing");
    return nullptr;
  }
  return &*it;
}

// `object[key]` unless absent or null.
const json* Optional(const json& object, std::string_view key) {
  const auto it = object.find(key);
  return it == object.end() || it->is_null() ? nullptr : &*it;
}

Status ParseVec3(const json& value,
                 const Where& where,
                 const std::string& key,
                 Eigen::Vector3d* out) {
  if (!value.is_array() || value.size() != 3) {
    return where.Fail(key, "expected an array of 3 numbers");
  }
  for (int i = 0; i < 3; ++i) {
    if (!value[i].is_number()) return where.Fail(key, "expected an array of 3 numbers");
    (*out)[i] = value[i].get<double>();
    if (!std::isfinite((*out)[i])) return where.Fail(key, "not finite");
  }
  return Status::Ok();
}

Status ParseCameras(const json& value,
                    const Where& where,
                    const std::string& key,
                    const Rig& rig,
                    std::vector<std::string>* out) {
  if (!value.is_array()) return where.Fail(key, "expected an array of camera names");
  for (const json& item : value) {
    if (!item.is_string()) return where.Fail(key, "expected an array of camera names");
    const std::string& camera = item.get_ref<const std::string&>();
    if (rig.Find(camera) == nullptr) {
      return where.Fail(key, StrCat("no camera named \"", camera, "\" in rig.yaml"));
    }
    out->push_back(camera);
  }
  return Status::Ok();
}

Status ParseBall(const json& value, const Where& where, const Rig& rig, TruthBall* ball) {
  if (!value.is_object()) return where.Fail("ball", "expected an object or null");
  Status status;
  const json* position = Required(value, "position", where, "ball", &status);
  if (position == nullptr) return status;
  TTV_RETURN_IF_ERROR(ParseVec3(*position, where, "ball.position", &ball->position));
  if (const json* velocity = Optional(value, "velocity")) {
    Eigen::Vector3d v;
    TTV_RETURN_IF_ERROR(ParseVec3(*velocity, where, "ball.velocity", &v));
    ball->velocity = v;
  }
  if (const json* spin = Optional(value, "spin")) {
    Eigen::Vector3d w;
    TTV_RETURN_IF_ERROR(ParseVec3(*spin, where, "ball.spin", &w));
    ball->spin = w;
  }
  const json* visible = Required(value, "visible_in", where, "ball", &status);
  if (visible == nullptr) return status;
  return ParseCameras(*visible, where, "ball.visible_in", rig, &ball->visible_in);
}

Status ParseRacket(const json& value, const Where& where, const Rig& rig, TruthRacket* racket) {
  if (!value.is_object()) return where.Fail("racket", "expected an object or null");
  Status status;
  const json* position = Required(value, "position", where, "racket", &status);
  if (position == nullptr) return status;
  TTV_RETURN_IF_ERROR(ParseVec3(*position, where, "racket.position", &racket->position));
  const json* normal = Required(value, "normal", where, "racket", &status);
  if (normal == nullptr) return status;
  TTV_RETURN_IF_ERROR(ParseVec3(*normal, where, "racket.normal", &racket->normal));
  if (racket->normal.norm() < 1e-9) return where.Fail("racket.normal", "zero vector");
  racket->normal.normalize();
  if (const json* speed = Optional(value, "speed")) {
    if (!speed->is_number()) return where.Fail("racket.speed", "expected a number");
    racket->speed = speed->get<double>();
  }
  if (const json* look = Optional(value, "look")) {
    if (!look->is_string()) return where.Fail("racket.look", "expected a string");
    racket->look = look->get<std::string>();
  }
  if (const json* q = Optional(value, "orientation")) {
    if (!q->is_array() || q->size() != 4 || !std::all_of(q->begin(), q->end(), [](const json& v) { return v.is_number(); })) {
      return where.Fail("racket.orientation", "expected [w, x, y, z]");
    }
    const Eigen::Quaterniond o((*q)[0].get<double>(), (*q)[1].get<double>(), (*q)[2].get<double>(), (*q)[3].get<double>());
    if (o.norm() < 1e-9) return where.Fail("racket.orientation", "zero quaternion");
    racket->tip = o.normalized() * Eigen::Vector3d::UnitX();
  }
  const json* visible = Required(value, "visible_in", where, "racket", &status);
  if (visible == nullptr) return status;
  return ParseCameras(*visible, where, "racket.visible_in", rig, &racket->visible_in);
}

Status ParseStroke(const json& value, const Where& where, TruthStroke* stroke) {
  if (!value.is_object()) return where.Fail("stroke", "expected an object or null");
  Status status;
  const json* type = Required(value, "type", where, "stroke", &status);
  if (type == nullptr) return status;
  ttvision::v1::StrokeType parsed = ttvision::v1::STROKE_TYPE_UNSPECIFIED;
  if (!type->is_string() ||
      !ttvision::v1::StrokeType_Parse(type->get_ref<const std::string&>(), &parsed) ||
      parsed == ttvision::v1::STROKE_TYPE_UNSPECIFIED) {
    return where.Fail("stroke.type",
                      StrCat("expected STROKE_TYPE_COUNTER_HIT | _LEFT_SPIN | _RIGHT_SPIN | "
                             "_TOP_SPIN | _BACK_SPIN, got ",
                             type->dump()));
  }
  stroke->type = static_cast<int>(parsed);
  if (const json* hit = Optional(value, "hit")) {
    if (!hit->is_boolean()) return where.Fail("stroke.hit", "expected true or false");
    stroke->hit = hit->get<bool>();
  }
  return Status::Ok();
}

Status ParseEvents(const json& value, const Where& where, std::vector<TruthEvent>* events) {
  if (!value.is_array()) return where.Fail("events", "expected an array");
  for (size_t i = 0; i < value.size(); ++i) {
    const json& item = value[i];
    const std::string key = StrCat("events[", i, "]");
    if (!item.is_object()) return where.Fail(key, "expected an object");
    TruthEvent event;
    Status status;
    const json* type = Required(item, "type", where, key, &status);
    if (type == nullptr) return status;
    const std::string text = type->is_string() ? type->get<std::string>() : type->dump();
    if (!kEventTypes.Parse(text, &event.type)) {
      return where.Fail(key + ".type", StrCat("expected ", kEventTypes.List(), ", got \"", text, "\""));
    }
    const json* timestamp = Required(item, "timestamp_ns", where, key, &status);
    if (timestamp == nullptr) return status;
    TTV_RETURN_IF_ERROR(ParseInt64(*timestamp, where, key + ".timestamp_ns", &event.timestamp_ns));
    if (const json* position = Optional(item, "position")) {
      Eigen::Vector3d p;
      TTV_RETURN_IF_ERROR(ParseVec3(*position, where, key + ".position", &p));
      event.position = p;
    }
    for (auto [name, field] : {std::pair{"velocity_in", &event.velocity_in}, std::pair{"velocity_out", &event.velocity_out}}) {
      if (const json* v = Optional(item, name)) {
        Eigen::Vector3d p;
        TTV_RETURN_IF_ERROR(ParseVec3(*v, where, StrCat(key, ".", name), &p));
        *field = p;
      }
    }
    events->push_back(event);
  }
  return Status::Ok();
}

Status ParseFrame(std::string_view text, const Where& where, const Rig& rig, TruthFrame* frame) {
  json object;
  try {
    object = json::parse(text);
  } catch (const json::exception& error) {  // parse_error, or out_of_range for a number too large
    std::string message = error.what();
    if (const size_t end = message.find("] "); end != std::string::npos) {
      message = message.substr(end + 2);
    }
    return Status::Invalid(StrCat(where.name, ":", where.line, ": not JSON: ", message));
  }
  if (!object.is_object()) {
    return Status::Invalid(StrCat(where.name, ":", where.line, ": expected a JSON object"));
  }
  frame->line = where.line;
  Status status;
  const json* index = Required(object, "frame", where, "", &status);
  if (index == nullptr) return status;
  TTV_RETURN_IF_ERROR(ParseInt64(*index, where, "frame", &frame->frame));
  const json* timestamp = Required(object, "timestamp_ns", where, "", &status);
  if (timestamp == nullptr) return status;
  TTV_RETURN_IF_ERROR(ParseInt64(*timestamp, where, "timestamp_ns", &frame->timestamp_ns));
  if (const json* ball = Optional(object, "ball")) {
    frame->ball.emplace();
    TTV_RETURN_IF_ERROR(ParseBall(*ball, where, rig, &*frame->ball));
  }
  if (const json* racket = Optional(object, "racket")) {
    frame->racket.emplace();
    TTV_RETURN_IF_ERROR(ParseRacket(*racket, where, rig, &*frame->racket));
  }
  if (const json* stroke = Optional(object, "stroke")) {
    frame->stroke.emplace();
    TTV_RETURN_IF_ERROR(ParseStroke(*stroke, where, &*frame->stroke));
  }
  if (const json* events = Optional(object, "events")) {
    TTV_RETURN_IF_ERROR(ParseEvents(*events, where, &frame->events));
  }
  return Status::Ok();
}

int CountSeeing(const Rig& rig, const std::vector<std::string>& visible_in, bool ball) {
  int count = 0;
  for (size_t i = 0; i < visible_in.size(); ++i) {
    if (std::find(visible_in.begin(), visible_in.begin() + static_cast<long>(i), visible_in[i]) !=
        visible_in.begin() + static_cast<long>(i)) {
      continue;  // listed twice
    }
    const RigCamera* camera = rig.Find(visible_in[i]);
    if (camera != nullptr && (ball ? camera->SeesBall() : camera->SeesRacket())) ++count;
  }
  return count;
}

// Index of the last frame at or before `timestamp_ns` (nullopt if none) and of the first frame
// after it (nullopt if none).
std::pair<std::optional<size_t>, std::optional<size_t>> Bracket(const Truth& truth,
                                                                int64_t timestamp_ns) {
  const auto& frames = truth.frames;
  const auto after =
      std::upper_bound(frames.begin(), frames.end(), timestamp_ns,
                       [](int64_t t, const TruthFrame& frame) { return t < frame.timestamp_ns; });
  const size_t j = static_cast<size_t>(after - frames.begin());
  std::optional<size_t> before;
  if (j > 0) before = j - 1;
  std::optional<size_t> next;
  if (j < frames.size()) next = j;
  return {before, next};
}

Eigen::Vector3d Extrapolate(const TruthFrame& frame, int64_t timestamp_ns) {
  const double dt_s = static_cast<double>(timestamp_ns - frame.timestamp_ns) * 1e-9;
  const TruthBall& ball = *frame.ball;
  return ball.velocity ? Eigen::Vector3d(ball.position + *ball.velocity * dt_s) : ball.position;
}

}  // namespace

std::string_view TruthEventTypeName(TruthEventType type) { return kEventTypes.Name(type, "bounce"); }

Result<std::vector<TruthFrame>> ParseTruthFrames(std::string_view text,
                                                 const std::string& name,
                                                 const Rig& rig) {
  std::vector<TruthFrame> frames;
  const Status status = ForEachLine(text, [&](int line, std::string_view content) -> Status {
    const Where where{name, line};
    TruthFrame frame;
    TTV_RETURN_IF_ERROR(ParseFrame(content, where, rig, &frame));
    if (!frames.empty() && frame.timestamp_ns <= frames.back().timestamp_ns) {
      return where.Fail("timestamp_ns",
                        StrCat("must increase, got ", frame.timestamp_ns, " after ",
                               frames.back().timestamp_ns, " (line ", frames.back().line, ")"));
    }
    frames.push_back(std::move(frame));
    return Status::Ok();
  });
  if (!status.ok()) return status;
  return frames;
}

Result<Truth> ReadTruth(const std::string& dataset_dir) {
  const std::filesystem::path dir(dataset_dir);
  if (!std::filesystem::is_directory(dir)) {
    return Status::NotFound(StrCat(dataset_dir, ": not a dataset folder"));
  }
  const std::string rig_path = (dir / "rig.yaml").string();
  const std::string truth_path = (dir / "truth.jsonl").string();
  if (!std::filesystem::exists(rig_path)) return Status::NotFound(StrCat(rig_path, ": missing"));
  if (!std::filesystem::exists(truth_path)) {
    return Status::NotFound(StrCat(truth_path, ": missing (the dataset has no ground truth)"));
  }
  Result<Rig> rig = ReadRig(rig_path);
  if (!rig.ok()) return rig.status();
  if (!(rig->frame_rate > 0.0)) {
    return Status::Invalid(StrCat(rig_path, ": frame_rate: must be > 0, got ", rig->frame_rate));
  }
  const Result<std::string> text = ReadFileToString(truth_path);
  if (!text.ok()) return text.status();
  Result<std::vector<TruthFrame>> frames = ParseTruthFrames(*text, truth_path, *rig);
  if (!frames.ok()) return frames.status();
  Truth truth;
  truth.rig = std::move(rig).value();
  truth.frames = std::move(frames).value();
  return truth;
}

bool BallVisible(const Truth& truth, const TruthFrame& frame) {
  return frame.ball && CountSeeing(truth.rig, frame.ball->visible_in, true) >= 2;
}

bool RacketVisible(const Truth& truth, const TruthFrame& frame) {
  return frame.racket && CountSeeing(truth.rig, frame.racket->visible_in, false) >= 2;
}

std::optional<size_t> NearestFrame(const Truth& truth, int64_t timestamp_ns, double max_offset_ns) {
  const auto [before, after] = Bracket(truth, timestamp_ns);
  std::optional<size_t> nearest;
  double best = 0.0;
  for (const std::optional<size_t>& index : {before, after}) {
    if (!index) continue;
    const double offset =
        std::abs(static_cast<double>(timestamp_ns - truth.frames[*index].timestamp_ns));
    if (!nearest || offset < best) {
      nearest = index;
      best = offset;
    }
  }
  if (!nearest || best > max_offset_ns) return std::nullopt;
  return nearest;
}

std::optional<Eigen::Vector3d> BallPositionAt(const Truth& truth, int64_t timestamp_ns) {
  const auto [before, after] = Bracket(truth, timestamp_ns);
  const auto has_ball = [&](const std::optional<size_t>& index) {
    return index && truth.frames[*index].ball.has_value();
  };
  if (has_ball(before) && truth.frames[*before].timestamp_ns == timestamp_ns) {
    return truth.frames[*before].ball->position;
  }
  if (!has_ball(before) && !has_ball(after)) return std::nullopt;
  if (!has_ball(before)) return Extrapolate(truth.frames[*after], timestamp_ns);
  if (!has_ball(after)) return Extrapolate(truth.frames[*before], timestamp_ns);

  const TruthFrame& f0 = truth.frames[*before];
  const TruthFrame& f1 = truth.frames[*after];
  if (!f1.events.empty()) {
    int64_t first = f1.events.front().timestamp_ns;
    int64_t last = first;
    for (const TruthEvent& event : f1.events) {
      first = std::min(first, event.timestamp_ns);
      last = std::max(last, event.timestamp_ns);
    }
    bool use_before;
    if (timestamp_ns <= first) {
      use_before = true;
    } else if (timestamp_ns >= last) {
      use_before = false;
    } else {
      use_before = timestamp_ns - f0.timestamp_ns <= f1.timestamp_ns - timestamp_ns;
    }
    return Extrapolate(use_before ? f0 : f1, timestamp_ns);
  }
  const double dt_s = static_cast<double>(f1.timestamp_ns - f0.timestamp_ns) * 1e-9;
  const double s = static_cast<double>(timestamp_ns - f0.timestamp_ns) * 1e-9 / dt_s;
  const Eigen::Vector3d& p0 = f0.ball->position;
  const Eigen::Vector3d& p1 = f1.ball->position;
  if (!f0.ball->velocity || !f1.ball->velocity) return Eigen::Vector3d(p0 + s * (p1 - p0));
  const double s2 = s * s;
  const double s3 = s2 * s;
  const double h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
  const double h10 = s3 - 2.0 * s2 + s;
  const double h01 = -2.0 * s3 + 3.0 * s2;
  const double h11 = s3 - s2;
  return Eigen::Vector3d(h00 * p0 + h10 * dt_s * *f0.ball->velocity + h01 * p1 +
                         h11 * dt_s * *f1.ball->velocity);
}

std::optional<RacketPoseTruth> RacketPoseAt(const Truth& truth, int64_t timestamp_ns) {
  const auto [before, after] = Bracket(truth, timestamp_ns);
  const auto has_racket = [&](const std::optional<size_t>& index) {
    return index && truth.frames[*index].racket.has_value();
  };
  const auto pose_of = [&](size_t index) {
    const TruthRacket& racket = *truth.frames[index].racket;
    return RacketPoseTruth{racket.position, racket.normal};
  };
  if (!has_racket(before) && !has_racket(after)) return std::nullopt;
  if (!has_racket(after)) return pose_of(*before);
  if (!has_racket(before)) return pose_of(*after);
  const TruthFrame& f0 = truth.frames[*before];
  const TruthFrame& f1 = truth.frames[*after];
  const double s = static_cast<double>(timestamp_ns - f0.timestamp_ns) /
                   static_cast<double>(f1.timestamp_ns - f0.timestamp_ns);
  // A racket that moved farther than its speeds allow between the frames jumped (the static
  // poses of racket_poses): no interpolation, the nearer frame's pose.
  if (f0.racket->speed && f1.racket->speed) {
    const double dt = 1e-9 * static_cast<double>(f1.timestamp_ns - f0.timestamp_ns);
    const double reach = (std::max(*f0.racket->speed, *f1.racket->speed) + 1.0) * dt * 2.0;
    if ((f1.racket->position - f0.racket->position).norm() > reach) return pose_of(s <= 0.5 ? *before : *after);
  }
  RacketPoseTruth pose;
  pose.position = (1.0 - s) * f0.racket->position + s * f1.racket->position;
  const Eigen::Vector3d normal = (1.0 - s) * f0.racket->normal + s * f1.racket->normal;
  // Opposite normals have no interpolation; keep the nearer frame's.
  if (normal.norm() < 1e-9) return pose_of(s <= 0.5 ? *before : *after);
  pose.normal = normal.normalized();
  return pose;
}

}  // namespace ttv
