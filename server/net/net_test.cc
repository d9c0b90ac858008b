#include <gtest/gtest.h>

#include <thread>

#include "net/auth.h"
#include "net/hub.h"
#include "net/router.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv::net {
namespace {

TEST(Router, MatchesPatternsAndReportsUnknownRoutesAndMethods) {
  Router router;
  router.Add("GET", "/api/recordings/{id}", [](const HttpRequest& r) {
    return HttpResponse::Json(200, "\"" + r.params.at("id") + "\"");
  });
  router.Add("DELETE", "/api/recordings/{id}", [](const HttpRequest&) { return HttpResponse::Json(204, ""); });
  HttpRequest get;
  get.method = "GET";
  get.path = "/api/recordings/abc";
  EXPECT_EQ(router.DispatchAndWait(get).body, "\"abc\"");
  get.path = "/api/recordings/abc/extra";
  EXPECT_EQ(router.DispatchAndWait(get).status, 404);
  HttpRequest post = get;
  post.method = "POST";
  post.path = "/api/recordings/x";
  const HttpResponse r = router.DispatchAndWait(post);
  EXPECT_EQ(r.status, 405);
  ASSERT_EQ(r.headers.size(), 1u);
  EXPECT_EQ(r.headers[0].second, "GET, DELETE");
  EXPECT_NE(r.body.find("\"code\": \"method_not_allowed\""), std::string::npos);
}

TEST(Router, ErrorBodiesEscapeTheirMessage) {
  EXPECT_EQ(HttpResponse::Error(400, "bad_json", "a \"quote\"\n").body,
            "{\"error\": {\"code\": \"bad_json\", \"message\": \"a \\\"quote\\\"\\n\"}}");
}

TEST(PercentDecode, DecodesAndRejectsMalformedEscapesAndNul) {
  std::string out;
  EXPECT_TRUE(PercentDecode("/a%2e%2E/b%20c", &out));
  EXPECT_EQ(out, "/a../b c");
  EXPECT_FALSE(PercentDecode("/a%2", &out));
  EXPECT_FALSE(PercentDecode("/a%zz", &out));
  EXPECT_FALSE(PercentDecode("/a%00b", &out));
  std::map<std::string, std::string> query;
  EXPECT_TRUE(ParseQuery("topics=ball%2Cracket&x=1+2", &query));
  EXPECT_EQ(query["topics"], "ball,racket");
  EXPECT_EQ(query["x"], "1 2");
}

TEST(Auth, ConstantTimeEqualsAndSessions) {
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abcd"));
  EXPECT_FALSE(ConstantTimeEquals("", ""));  // an empty token never authenticates
  const std::string token = RandomToken();
  EXPECT_EQ(token.size(), 64u);
  EXPECT_NE(token, RandomToken());
  Authenticator auth(token, false, std::chrono::seconds(60));
  EXPECT_TRUE(auth.Authenticate("Bearer " + token, ""));
  EXPECT_FALSE(auth.Authenticate("Bearer " + token + "x", ""));
  EXPECT_FALSE(auth.Authenticate(token, ""));
  const std::string cookie = auth.NewSessionCookie();
  EXPECT_NE(cookie.find("HttpOnly"), std::string::npos);
  EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos);
  const std::string pair = cookie.substr(0, cookie.find(';'));
  EXPECT_TRUE(auth.Authenticate("", "other=1; " + pair));
  EXPECT_FALSE(auth.Authenticate("", "ttvision_session=forged"));
  EXPECT_TRUE(IsLoopback("127.0.0.1"));
  EXPECT_FALSE(IsLoopback("0.0.0.0"));
}

TEST(Topics, ParseListsAndNameTheUnknown) {
  TopicMask mask = 0;
  std::string error;
  ASSERT_TRUE(ParseTopics("ball,stroke", &mask, &error));
  EXPECT_EQ(mask, Bit(Topic::kBall) | Bit(Topic::kStroke) | Bit(Topic::kServerInfo));
  EXPECT_FALSE(ParseTopics("ball,wind", &mask, &error));
  EXPECT_NE(error.find("\"wind\""), std::string::npos);
  EXPECT_FALSE(DefaultTopics() & Bit(Topic::kPreview));
  EXPECT_TRUE(DefaultTopics() & Bit(Topic::kStatus));
  EXPECT_TRUE(IsDroppable(Topic::kBall));
  EXPECT_FALSE(IsDroppable(Topic::kStroke));
}

class FakeClient : public ClientSink {
 public:
  explicit FakeClient(TopicMask mask) : mask_(mask) {}
  TopicMask topics() const override { return mask_; }
  void Enqueue(Topic topic, std::shared_ptr<const std::string> body) override {
    received.emplace_back(topic, std::move(body));
  }
  uint64_t dropped() const override { return 3; }
  void Shutdown() override { shut = true; }
  std::vector<std::pair<Topic, std::shared_ptr<const std::string>>> received;
  bool shut = false;

 private:
  TopicMask mask_;
};

TEST(Hub, SerialisesOnceAndFansOutByTopic) {
  Hub hub;
  auto balls = std::make_shared<FakeClient>(Bit(Topic::kBall));
  auto all = std::make_shared<FakeClient>(DefaultTopics());
  hub.Join(balls);
  hub.Join(all);
  EXPECT_TRUE(hub.Wants("ball"));
  EXPECT_FALSE(hub.Wants("preview"));
  auto ball = std::make_shared<ttvision::v1::Envelope>();
  ball->mutable_ball()->set_frame(7);
  hub.Publish(ball);
  auto stroke = std::make_shared<ttvision::v1::Envelope>();
  stroke->mutable_stroke()->set_frame(9);
  hub.Publish(stroke);
  ASSERT_EQ(balls->received.size(), 1u);
  ASSERT_EQ(all->received.size(), 2u);
  EXPECT_EQ(balls->received[0].second.get(), all->received[0].second.get());  // one string
  ttvision::v1::Envelope decoded;
  ASSERT_TRUE(decoded.ParseFromString(*all->received[1].second));
  EXPECT_EQ(decoded.stroke().frame(), 9u);
  EXPECT_EQ(hub.stats().clients, 2u);
  EXPECT_EQ(hub.stats().messages_dropped, 6u);
  hub.Leave(balls.get());
  EXPECT_EQ(hub.stats().clients, 1u);
  EXPECT_EQ(hub.stats().messages_dropped, 6u);  // the departed client's drops still count
  hub.ShutdownAll();
  EXPECT_TRUE(all->shut);
}

}  // namespace
}  // namespace ttv::net
