// The online stroke classifier on exact synthetic swings: the peak's instant from the two-piece
// fit, one peak per swing, the gate, the ball trigger, and never two events for one swing.
#include "stroke/online.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace ttv::stroke {
namespace {

// A straight swing along +x: at rest, constant acceleration to `peak_mps` at `contact_s`,
// constant deceleration to rest over `follow_s`, then at rest.
struct Swing {
  double contact_s = 1.0;
  double peak_mps = 4.0;
  double accelerate_s = 0.15;
  double follow_s = 0.1;

  double Travel(double t) const {
    const double a = peak_mps / accelerate_s, d = peak_mps / follow_s;
    const double tau = t - contact_s;
    if (tau <= -accelerate_s) return -0.5 * a * accelerate_s * accelerate_s;
    if (tau <= 0.0) return -0.5 * a * accelerate_s * accelerate_s + 0.5 * a * (tau + accelerate_s) * (tau + accelerate_s);
    const double into = std::min(tau, follow_s);
    return peak_mps * into - 0.5 * d * into * into;
  }
};

PoseSample PoseAt(const Swing& swing, double t) {
  PoseSample p;
  p.timestamp_ns = static_cast<int64_t>(std::llround(t * 1e9));
  p.position = Eigen::Vector3d(-2.0 + swing.Travel(t), -0.2, 0.2);
  p.normal = Eigen::Vector3d::UnitX();
  return p;
}

std::vector<SwingPeak> Peaks(const Swing& swing, double fps, double offset_s) {
  SwingSegmenter segmenter{SwingOptions{}};
  std::vector<SwingPeak> peaks;
  for (double t = offset_s; t < 2.0; t += 1.0 / fps) {
    if (std::optional<SwingPeak> peak = segmenter.Add(PoseAt(swing, t))) peaks.push_back(*peak);
  }
  return peaks;
}

TEST(SwingSegmenter, FindsOnePeakPerSwingAtItsInstant) {
  for (const double fps : {100.0, 150.0, 200.0}) {
    for (const double offset : {0.0, 0.0013, 0.0031}) {
      const Swing swing;
      const std::vector<SwingPeak> peaks = Peaks(swing, fps, offset);
      ASSERT_EQ(peaks.size(), 1u) << fps << " fps";
      // The fit puts the knot within a fraction of a frame of the true peak; the fastest sample
      // alone could be half a frame off, and the central difference blunts the peak.
      EXPECT_NEAR(peaks[0].timestamp_ns * 1e-9, swing.contact_s, 0.25 / fps) << fps << " fps, offset " << offset;
      EXPECT_GT(peaks[0].speed_mps, 0.7 * swing.peak_mps);
      // Confirmed once the speed is down by a quarter, not at the end of the swing (0.1 s).
      EXPECT_LT(peaks[0].confirmed_ns * 1e-9 - swing.contact_s, 0.08);
    }
  }
}

TEST(SwingSegmenter, IgnoresSlowMotion) {
  Swing slow;
  slow.peak_mps = 0.8;
  EXPECT_TRUE(Peaks(slow, 150.0, 0.0).empty());
}

// A model whose output is fixed by its biases: zero weights, bias `hot` high.
Mlp Constant(int inputs, int hidden, int classes, int hot) {
  MlpShape shape{inputs, hidden, classes};
  Mlp model = Mlp::Create(shape).value();
  MlpParameters* p = model.mutable_parameters();
  p->w1.setZero();
  p->w2.setZero();
  p->b2.setZero();
  p->b2[hot] = 5.0f;
  return model;
}

std::unique_ptr<StrokeClassifier> Classifier(int type, bool gate_says_stroke) {
  return StrokeClassifier::Create(StrokeClassifierOptions{}, Constant(180, 4, 5, type - 1),
                                  Constant(180, 4, 2, gate_says_stroke ? 1 : 0))
      .value();
}

// Two seconds of `swing` at 150 fps through `classifier`: the racket seen until `lost_after_s`
// after the contact and, with `ball`, the ball's new track leaving the racket from 15 ms after it
// (confirmed 2-3 frames after the contact).
std::vector<StrokeEvent> Events(StrokeClassifier* classifier,
                                const Swing& swing,
                                double lost_after_s = 1e9,
                                bool ball = false) {
  std::vector<StrokeEvent> events;
  uint64_t frame = 0;
  for (double t = 0.0; t < 2.0; t += 1.0 / 150.0, ++frame) {
    const PoseSample pose = PoseAt(swing, t);
    std::optional<BallSample> b;
    if (ball && t > swing.contact_s + 0.015) {
      b.emplace();
      b->timestamp_ns = pose.timestamp_ns;
      b->position = PoseAt(swing, swing.contact_s).position + Eigen::Vector3d(8.0 * (t - swing.contact_s), 0, 0.02);
      b->velocity = Eigen::Vector3d(8.0, 0.0, 0.5);
      b->track_id = 7;
      b->measured = true;
    }
    const bool seen = t < swing.contact_s + lost_after_s;
    if (std::optional<StrokeEvent> e = classifier->Update(frame, pose.timestamp_ns, seen ? &pose : nullptr, b ? &*b : nullptr)) {
      events.push_back(*e);
    }
  }
  return events;
}

TEST(StrokeClassifier, OneEventPerSwingAtThePeak) {
  std::unique_ptr<StrokeClassifier> classifier = Classifier(4, true);
  const Swing swing;
  const std::vector<StrokeEvent> events = Events(classifier.get(), swing);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].type, 4);
  EXPECT_EQ(events[0].trigger, StrokeTrigger::kPeakSpeed);
  EXPECT_EQ(events[0].stroke_id, 1u);
  EXPECT_NEAR(events[0].timestamp_ns * 1e-9, swing.contact_s, 0.25 / 150.0);
  EXPECT_GT(events[0].probabilities[3], 0.9f);
  EXPECT_NEAR(events[0].gate_probability, 1.0, 0.01);
  // Classified a few frames after the contact.
  EXPECT_GT(events[0].frame, static_cast<uint64_t>(swing.contact_s * 150.0));
  EXPECT_LT(events[0].frame, static_cast<uint64_t>(swing.contact_s * 150.0) + 10);
}

TEST(StrokeClassifier, TheGateRejectsASwingThatIsNoStroke) {
  std::unique_ptr<StrokeClassifier> classifier = Classifier(1, false);
  EXPECT_TRUE(Events(classifier.get(), Swing{}).empty());
}

TEST(StrokeClassifier, TheBallLeavingTheRacketTriggersAtOnceAndOnlyOnce) {
  std::unique_ptr<StrokeClassifier> classifier = Classifier(2, false);  // the gate would refuse
  const Swing swing;
  const std::vector<StrokeEvent> events = Events(classifier.get(), swing, 1e9, /*ball=*/true);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].trigger, StrokeTrigger::kBallContact);
  EXPECT_EQ(events[0].type, 2);
  EXPECT_LE(events[0].frame, static_cast<uint64_t>(std::ceil((swing.contact_s + 0.015) * 150.0)) + 1);
  EXPECT_NEAR(events[0].timestamp_ns * 1e-9, swing.contact_s, 1.0 / 150.0);
}

TEST(StrokeClassifier, ARacketLostRightAfterTheContactStillGivesItsStroke) {
  std::unique_ptr<StrokeClassifier> classifier = Classifier(3, true);
  const Swing swing;
  const std::vector<StrokeEvent> events = Events(classifier.get(), swing, /*lost_after_s=*/0.02);  // 3 frames
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].type, 3);
  EXPECT_NEAR(events[0].timestamp_ns * 1e-9, swing.contact_s, 2.0 / 150.0);
  // Decided once the racket has been gone for max_gap_s.
  EXPECT_LE(events[0].frame, static_cast<uint64_t>((swing.contact_s + 0.02 + 0.06) * 150.0));
}

// Unsure (the top probability under abstain_below): no type, the probabilities kept. The event
// carries the racket's motion at the contact; a model on the contact's quantities alone (10
// inputs) and a gate on the window with them (190) are taken by their sizes.
TEST(StrokeClassifier, AbstainsWhenUnsureAndCarriesTheContact) {
  Mlp unsure = Constant(kContactFeatures, 4, 5, 0);
  unsure.mutable_parameters()->b2.setZero();  // all five at 0.2
  std::unique_ptr<StrokeClassifier> classifier =
      StrokeClassifier::Create(StrokeClassifierOptions{}, unsure, Constant(180 + kContactFeatures, 4, 2, 1)).value();
  const Swing swing;
  const std::vector<StrokeEvent> events = Events(classifier.get(), swing);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].type, 0);
  EXPECT_NEAR(events[0].probabilities[0], 0.2f, 1e-5);
  ASSERT_TRUE(events[0].contact.has_value());
  EXPECT_NEAR(events[0].contact->speed_mps, swing.peak_mps, 0.4);
  EXPECT_NEAR(events[0].contact->direction_azimuth_deg, 0.0, 1.0);
  EXPECT_NEAR(events[0].contact->direction_elevation_deg, 0.0, 1.0);
  // Sure: the type.
  StrokeClassifierOptions lenient;
  lenient.abstain_below = 0.1;
  classifier = StrokeClassifier::Create(lenient, unsure, Constant(180, 4, 2, 1)).value();
  const std::vector<StrokeEvent> decided = Events(classifier.get(), swing);
  ASSERT_EQ(decided.size(), 1u);
  EXPECT_GE(decided[0].type, 1);
}

TEST(StrokeClassifier, RefusesModelsOfTheWrongShape) {
  const Result<std::unique_ptr<StrokeClassifier>> wrong =
      StrokeClassifier::Create(StrokeClassifierOptions{}, Constant(90, 4, 5, 0), Constant(180, 4, 2, 0));
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("90-4-5"), std::string::npos) << wrong.status().message();
  const Result<std::unique_ptr<StrokeClassifier>> gate =
      StrokeClassifier::Create(StrokeClassifierOptions{}, Constant(180, 4, 5, 0), Constant(180, 4, 5, 0));
  ASSERT_FALSE(gate.ok());
  EXPECT_NE(gate.status().message().find("gate"), std::string::npos) << gate.status().message();
}

}  // namespace
}  // namespace ttv::stroke
