#include "msg/json.h"

#include <gtest/gtest.h>

#include <random>

#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

using ttvision::v1::Envelope;

TEST(EnvelopeJson, PrintsDefaultsAndCanonicalNames) {
  Envelope envelope;
  envelope.set_seq(7);
  envelope.set_publish_time_ns(1'700'000'000'123'456'789ULL);
  auto* ball = envelope.mutable_ball();
  ball->set_frame(42);
  ball->set_timestamp_ns(1'700'000'000'000'000'001ULL);
  ball->mutable_position()->set_x(0.5);
  ball->set_measured(false);
  const std::string json = EnvelopeToJson(envelope);
  EXPECT_NE(json.find("\"timestampNs\":\"1700000000000000001\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"publishTimeNs\":\"1700000000123456789\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"seq\":\"7\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"measured\":false"), std::string::npos) << json;
  EXPECT_NE(json.find("\"spinValid\":false"), std::string::npos) << json;
  EXPECT_NE(json.find("\"positionCovariance\":[]"), std::string::npos) << json;
  EXPECT_NE(json.find("\"trackId\":0"), std::string::npos) << json;
  EXPECT_EQ(json.find('\n'), std::string::npos);
  EXPECT_EQ(TopicOf(envelope), "/ball");
}

TEST(EnvelopeJson, EnumsByName) {
  Envelope envelope;
  auto* stroke = envelope.mutable_stroke();
  stroke->set_type(ttvision::v1::STROKE_TYPE_TOP_SPIN);
  for (float p : {0.01f, 0.02f, 0.03f, 0.9f, 0.04f}) stroke->add_probabilities(p);
  const std::string json = EnvelopeToJson(envelope);
  EXPECT_NE(json.find("\"type\":\"STROKE_TYPE_TOP_SPIN\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"trigger\":\"STROKE_TRIGGER_UNSPECIFIED\""), std::string::npos) << json;
}

TEST(EnvelopeJson, RoundTripsRandomMessages) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> uniform(-10.0, 10.0);
  for (int i = 0; i < 200; ++i) {
    Envelope envelope;
    envelope.set_seq(rng());
    envelope.set_publish_time_ns(rng());
    if (i % 2 == 0) {
      auto* racket = envelope.mutable_racket();
      racket->set_timestamp_ns(rng());
      racket->mutable_position()->set_x(uniform(rng));
      racket->mutable_normal()->set_z(uniform(rng));
      racket->mutable_orientation()->set_w(uniform(rng));
      racket->set_confidence(static_cast<float>(uniform(rng)));
      racket->set_face(ttvision::v1::RACKET_FACE_BLACK);
    } else {
      auto* prediction = envelope.mutable_prediction();
      prediction->set_frame(rng());
      for (int k = 0; k < 50; ++k) {
        auto* point = prediction->add_path();
        point->set_timestamp_ns(rng());
        point->mutable_position()->set_y(uniform(rng));
      }
      prediction->mutable_hitting_plane()->set_x(uniform(rng));
    }
    Envelope parsed;
    ASSERT_TRUE(EnvelopeFromJson(EnvelopeToJson(envelope), &parsed).ok());
    EXPECT_EQ(parsed.SerializeAsString(), envelope.SerializeAsString());
  }
}

TEST(EnvelopeJson, RejectsUnknownFieldsByName) {
  Envelope envelope;
  const Status status = EnvelopeFromJson(R"({"seq":"1","bogusField":3})", &envelope);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("bogusField"), std::string::npos) << status.message();
}

TEST(EnvelopeJson, TopicsPerCamera) {
  Envelope envelope;
  envelope.mutable_image()->set_camera("cam2");
  EXPECT_EQ(TopicOf(envelope), "/cam2/image");
  envelope.mutable_observations()->set_camera("cam0");
  EXPECT_EQ(TopicOf(envelope), "/cam0/observations");
  envelope.clear_payload();
  EXPECT_EQ(TopicOf(envelope), "");
}

}  // namespace
}  // namespace ttv
