#include "eval/results.h"

#include <Eigen/Geometry>
#include <limits>

#include "core/file_util.h"
#include "msg/json.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

Eigen::Vector3d ToVector(const ttvision::v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }

Status ToTimestamp(uint64_t value, const std::string& name, int line, int64_t* out) {
  if (value > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
    return Status::Invalid(StrCat(name, ":", line, ": timestampNs: out of range, got ", value));
  }
  *out = static_cast<int64_t>(value);
  return Status::Ok();
}

}  // namespace

Result<std::vector<ResultRecord>> ParseResults(std::string_view text,
                                               const std::string& name,
                                               std::vector<PredictionRecord>* predictions,
                                               std::vector<BounceRecord>* bounces) {
  using ttvision::v1::Envelope;
  std::vector<ResultRecord> records;
  const Status status = ForEachLine(text, [&](int line, std::string_view content) -> Status {
    Envelope envelope;
    const Status parsed = EnvelopeFromJson(content, &envelope);
    if (!parsed.ok()) return Status::Invalid(StrCat(name, ":", line, ": ", parsed.message()));
    ResultRecord record;
    record.line = line;
    switch (envelope.payload_case()) {
      case Envelope::kBall: {
        const auto& ball = envelope.ball();
        if (ball.track_ended()) return Status::Ok();  // repeats the track's last state
        record.kind = ResultKind::kBall;
        record.frame = ball.frame();
        record.measured = ball.measured();
        record.position = ToVector(ball.position());
        record.track_id = ball.track_id();
        TTV_RETURN_IF_ERROR(ToTimestamp(ball.timestamp_ns(), name, line, &record.timestamp_ns));
        break;
      }
      case Envelope::kRacket: {
        const auto& racket = envelope.racket();
        if (racket.track_ended()) return Status::Ok();
        record.kind = ResultKind::kRacket;
        record.frame = racket.frame();
        record.measured = racket.measured();
        record.position = ToVector(racket.position());
        record.normal = ToVector(racket.normal());
        if (racket.orientation_valid()) {
          const auto& q = racket.orientation();
          const Eigen::Quaterniond o(q.w(), q.x(), q.y(), q.z());
          if (o.norm() > 1e-9) record.tip = o.normalized() * Eigen::Vector3d::UnitX();
        }
        TTV_RETURN_IF_ERROR(ToTimestamp(racket.timestamp_ns(), name, line, &record.timestamp_ns));
        break;
      }
      case Envelope::kStroke: {
        const auto& stroke = envelope.stroke();
        record.kind = ResultKind::kStroke;
        record.frame = stroke.frame();
        record.measured = true;
        record.stroke_type = static_cast<int>(stroke.type());
        record.probabilities.assign(stroke.probabilities().begin(), stroke.probabilities().end());
        TTV_RETURN_IF_ERROR(ToTimestamp(stroke.timestamp_ns(), name, line, &record.timestamp_ns));
        if (envelope.publish_time_ns() > 0) {
          TTV_RETURN_IF_ERROR(ToTimestamp(envelope.publish_time_ns(), name, line, &record.publish_time_ns));
        }
        break;
      }
      case Envelope::kPrediction: {
        if (predictions == nullptr) return Status::Ok();
        const auto& prediction = envelope.prediction();
        PredictionRecord out;
        out.line = line;
        out.frame = prediction.frame();
        out.track_id = prediction.track_id();
        TTV_RETURN_IF_ERROR(ToTimestamp(prediction.timestamp_ns(), name, line, &out.timestamp_ns));
        if (prediction.has_next_bounce()) {
          PredictionRecord::Point point;
          point.position = ToVector(prediction.next_bounce().position());
          TTV_RETURN_IF_ERROR(ToTimestamp(prediction.next_bounce().timestamp_ns(), name, line,
                                          &point.timestamp_ns));
          out.next_bounce = point;
        }
        for (const auto& item : prediction.path()) {
          PredictionRecord::Point point;
          point.position = ToVector(item.position());
          TTV_RETURN_IF_ERROR(ToTimestamp(item.timestamp_ns(), name, line, &point.timestamp_ns));
          out.path.push_back(point);
        }
        predictions->push_back(std::move(out));
        return Status::Ok();
      }
      case Envelope::kBounce: {
        if (bounces == nullptr) return Status::Ok();
        const auto& bounce = envelope.bounce();
        BounceRecord out;
        out.line = line;
        TTV_RETURN_IF_ERROR(ToTimestamp(bounce.timestamp_ns(), name, line, &out.timestamp_ns));
        out.position = ToVector(bounce.position());
        out.position_sigma_m = Eigen::Vector2d(bounce.position_sigma_x_m(), bounce.position_sigma_y_m());
        out.speed_in_mps = bounce.speed_in_mps();
        out.speed_out_mps = bounce.speed_out_mps();
        out.speed_in_sigma_mps = bounce.speed_in_sigma_mps();
        out.speed_out_sigma_mps = bounce.speed_out_sigma_mps();
        out.monocular = bounce.monocular();
        out.camera = bounce.camera();
        bounces->push_back(std::move(out));
        return Status::Ok();
      }
      default:
        return Status::Ok();  // other topics are not scored
    }
    records.push_back(std::move(record));
    return Status::Ok();
  });
  if (!status.ok()) return status;
  return records;
}

Result<std::vector<ResultRecord>> ReadResults(const std::string& path,
                                              std::vector<PredictionRecord>* predictions,
                                              std::vector<BounceRecord>* bounces) {
  const Result<std::string> text = ReadFileToString(path);
  if (!text.ok()) return text.status();
  return ParseResults(*text, path, predictions, bounces);
}

}  // namespace ttv
