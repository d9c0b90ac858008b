// The WebSocket session through a real socket: a client that stops reading loses the oldest
// stream messages of each topic past its queue limit, never a control message, and its seq
// numbers show the gaps; garbage closes only that client.
#include <gtest/gtest.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "net/server.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv::net {
namespace {

namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = boost::asio::ip::tcp;

struct Client {
  boost::asio::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};

  explicit Client(uint16_t port, const std::string& target = "/ws") {
    tcp::resolver resolver(ioc);
    boost::asio::connect(ws.next_layer(), resolver.resolve("127.0.0.1", std::to_string(port)));
    ws.next_layer().set_option(boost::asio::socket_base::receive_buffer_size(32 * 1024));
    ws.handshake("127.0.0.1", target);
  }
  ttvision::v1::Envelope Read() {
    beast::flat_buffer buffer;
    ws.read(buffer);
    ttvision::v1::Envelope e;
    EXPECT_TRUE(e.ParseFromString(beast::buffers_to_string(buffer.data())));
    return e;
  }
};

class WebSocketTest : public ::testing::Test {
 protected:
  void SetUp() override {
    NetOptions options;
    options.port = 0;
    options.client_queue_bytes = queue_bytes_;
    options.client_max_lag_s = max_lag_s_;
    options.client_ping_interval_s = ping_interval_s_;
    ttvision::v1::Envelope info;
    info.mutable_server_info()->set_schema_version(1);
    hub_.SetServerInfo(std::make_shared<std::string>(info.SerializeAsString()));
    server_ = Server::Start(options, &router_, &hub_, &auth_).value();
  }
  void TearDown() override { server_->Stop(); }

  void WaitForClients(uint32_t n) {
    for (int k = 0; k < 200 && hub_.stats().clients != n; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_EQ(hub_.stats().clients, n);
  }

  size_t queue_bytes_ = 64 * 1024;
  double max_lag_s_ = 600.0;  // the byte limit alone, unless a test says otherwise
  double ping_interval_s_ = 0.5;
  Router router_;
  Hub hub_;
  Authenticator auth_{"token", true, std::chrono::seconds(60)};
  std::unique_ptr<Server> server_;
};

TEST_F(WebSocketTest, AStalledClientLosesOldStreamMessagesNeverControlOnes) {
  Client client(server_->port());
  EXPECT_TRUE(client.Read().has_server_info());
  WaitForClients(1);
  const std::string padding(4000, 'x');
  for (int k = 0; k < 1500; ++k) {
    auto ball = std::make_shared<ttvision::v1::Envelope>();
    ball->mutable_ball()->set_frame(static_cast<uint64_t>(k));
    ball->mutable_ball()->add_position_covariance(0.0);
    ball->set_publish_time_ns(1);
    // About 4 kB each: 6 MB in all against a 64 kB queue (plus the socket buffers).
    ball->mutable_ball()->mutable_position()->set_x(k);
    ttvision::v1::Envelope padded = *ball;
    padded.mutable_ball()->mutable_position_covariance()->Resize(500, 1.0);
    hub_.Publish(std::make_shared<const ttvision::v1::Envelope>(padded));
    if (k % 300 == 0) {
      auto stroke = std::make_shared<ttvision::v1::Envelope>();
      stroke->mutable_stroke()->set_frame(static_cast<uint64_t>(k));
      hub_.Publish(stroke);
    }
  }
  auto status = std::make_shared<ttvision::v1::Envelope>();
  status->mutable_status()->set_fps(150.0);
  hub_.Publish(status);
  EXPECT_GT(hub_.stats().messages_dropped, 500u);
  // Now read everything that is left.
  std::vector<ttvision::v1::Envelope> got;
  while (got.empty() || !got.back().has_status()) got.push_back(client.Read());
  int strokes = 0, balls = 0;
  uint64_t last_seq = 0, last_frame = 0, gaps = 0;
  for (const auto& e : got) {
    if (e.has_stroke()) ++strokes;
    if (e.has_ball()) {
      if (balls > 0) EXPECT_GT(e.ball().frame(), last_frame);
      last_frame = e.ball().frame();
      ++balls;
    }
    if (e.seq() != last_seq + 1) ++gaps;
    last_seq = e.seq();
  }
  EXPECT_EQ(strokes, 5);
  EXPECT_LT(balls, 1500);
  EXPECT_GT(balls, 5);
  EXPECT_EQ(last_frame, 1499u);  // the newest survive
  EXPECT_GT(gaps, 0u);
  EXPECT_EQ(got.back().seq(), 1500u + 5u + 1u);  // seq counts what was queued, dropped or not
}

class WebSocketLagTest : public WebSocketTest {
 protected:
  void SetUp() override {
    queue_bytes_ = 16 << 20;  // the byte limit out of the way: the age limit alone
    max_lag_s_ = 0.3;
    ping_interval_s_ = 0.0;  // the queue's age limit alone, without the pings' flow control
    WebSocketTest::SetUp();
  }
};

TEST_F(WebSocketLagTest, StreamMessagesThatWaitedTooLongAreDroppedControlOnesNever) {
  Client client(server_->port());
  EXPECT_TRUE(client.Read().has_server_info());
  WaitForClients(1);
  // 6 MB of stream messages at once: the socket buffers fill (a few hundred kB), the rest waits
  // in the queue.
  auto publish_ball = [this](int k) {
    ttvision::v1::Envelope ball;
    ball.mutable_ball()->set_frame(static_cast<uint64_t>(k));
    ball.mutable_ball()->mutable_position_covariance()->Resize(500, 1.0);
    hub_.Publish(std::make_shared<const ttvision::v1::Envelope>(ball));
  };
  for (int k = 0; k < 1500; ++k) publish_ball(k);
  auto stroke = std::make_shared<ttvision::v1::Envelope>();
  stroke->mutable_stroke()->set_frame(7);
  hub_.Publish(stroke);
  const uint64_t dropped_before = hub_.stats().messages_dropped;
  // Later than the lag limit, one more: every ball still queued is stale now.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  publish_ball(1500);
  auto status = std::make_shared<ttvision::v1::Envelope>();
  status->mutable_status()->set_fps(150.0);
  hub_.Publish(status);
  EXPECT_GT(hub_.stats().messages_dropped, dropped_before);  // (a slow burst drops some already)
  std::vector<ttvision::v1::Envelope> got;
  while (got.empty() || !got.back().has_status()) got.push_back(client.Read());
  std::vector<uint64_t> frames;
  int strokes = 0;
  for (const auto& e : got) {
    if (e.has_ball()) frames.push_back(e.ball().frame());
    if (e.has_stroke()) ++strokes;
  }
  EXPECT_EQ(strokes, 1);  // waited, was not dropped
  ASSERT_GE(frames.size(), 2u);
  EXPECT_EQ(frames.back(), 1500u);  // the fresh one
  // The newest of the first burst were still queued at the second: dropped for their age (the
  // byte limit alone keeps the newest, up to 1499).
  EXPECT_LT(frames[frames.size() - 2], 1499u);
}

class WebSocketFlowTest : public WebSocketTest {
 protected:
  void SetUp() override {
    queue_bytes_ = 16 << 20;  // neither queue limit matters: the messages are small and few
    max_lag_s_ = 1.0;
    ping_interval_s_ = 0.2;
    WebSocketTest::SetUp();
  }
  void PublishBall(uint64_t frame) {
    auto ball = std::make_shared<ttvision::v1::Envelope>();
    ball->mutable_ball()->set_frame(frame);
    hub_.Publish(ball);
  }
  void PublishStatus() {
    auto status = std::make_shared<ttvision::v1::Envelope>();
    status->mutable_status()->set_fps(150.0);
    hub_.Publish(status);
  }
};

// The client reads nothing for 4 s: its answer to the server's ping is overdue, so what was
// published after about ping interval + lag limit never reaches it (it all fits the socket buffers,
// which the queue limits cannot reach), control messages still do, and once it has read its
// backlog and answered, the stream comes again.
TEST_F(WebSocketFlowTest, AClientBehindByMoreThanTheLagLimitGetsOnlyControlTopicsUntilItAnswers) {
  Client client(server_->port());
  EXPECT_TRUE(client.Read().has_server_info());
  WaitForClients(1);
  const auto start = std::chrono::steady_clock::now();
  auto since_start = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  std::vector<double> published_at;  // by frame
  bool seen_lagging = false;
  while (since_start() < 4.0) {
    published_at.push_back(since_start());
    PublishBall(published_at.size() - 1);
    seen_lagging = seen_lagging || hub_.stats().clients_lagging == 1;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(seen_lagging);
  auto stroke = std::make_shared<ttvision::v1::Envelope>();
  stroke->mutable_stroke()->set_frame(7);
  hub_.Publish(stroke);
  PublishStatus();
  std::vector<ttvision::v1::Envelope> got;
  while (got.empty() || !got.back().has_status()) got.push_back(client.Read());
  double newest_ball_s = -1.0;
  int strokes = 0;
  for (const auto& e : got) {
    if (e.has_ball()) newest_ball_s = published_at.at(e.ball().frame());
    if (e.has_stroke()) ++strokes;
  }
  EXPECT_EQ(strokes, 1);
  EXPECT_GE(newest_ball_s, 0.0);  // the first of them came
  // First ping within 0.2 s, overdue 1 s later: 1 s of slack for a busy machine.
  EXPECT_LT(newest_ball_s, 2.2);
  EXPECT_EQ(got.back().seq(), published_at.size() + 2u);  // seq counts the held ones too
  EXPECT_LT(got.size(), published_at.size());

  // Reading its backlog answered the ping: the stream comes again.
  for (int k = 0; k < 300 && hub_.stats().clients_lagging != 0; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(hub_.stats().clients_lagging, 0u);
  for (uint64_t k = 0; k < 20; ++k) PublishBall(100000 + k);
  PublishStatus();
  got.clear();
  while (got.empty() || !got.back().has_status()) got.push_back(client.Read());
  int balls = 0;
  for (const auto& e : got) balls += e.has_ball() ? 1 : 0;
  EXPECT_EQ(balls, 20);
}

// Foxglove's protocol on /foxglove: serverInfo and advertise first, then the subscribed channels
// as binary message data (opcode 0x01, subscription id, time, the payload); a bad message gets a
// status answer, not a closed connection.
TEST_F(WebSocketTest, FoxgloveClientsSubscribeToChannels) {
  Rig rig;
  RigCamera cam;
  cam.model.name = "cam0";
  rig.cameras.push_back(cam);
  hub_.SetRig(rig);
  boost::asio::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
  tcp::resolver resolver(ioc);
  boost::asio::connect(ws.next_layer(), resolver.resolve("127.0.0.1", std::to_string(server_->port())));
  ws.set_option(websocket::stream_base::decorator([](websocket::request_type& request) {
    request.set(beast::http::field::sec_websocket_protocol, "foxglove.websocket.v1");
  }));
  websocket::response_type response;
  ws.handshake(response, "127.0.0.1", "/foxglove");
  EXPECT_EQ(response[beast::http::field::sec_websocket_protocol], "foxglove.websocket.v1");
  auto read_text = [&ws] {
    beast::flat_buffer buffer;
    ws.read(buffer);
    EXPECT_TRUE(ws.got_text());
    return nlohmann::json::parse(beast::buffers_to_string(buffer.data()));
  };
  EXPECT_EQ(read_text()["op"], "serverInfo");
  const nlohmann::json advertise = read_text();
  ASSERT_EQ(advertise["op"], "advertise");
  std::map<std::string, uint32_t> ids;
  for (const auto& c : advertise["channels"]) {
    ids[c["topic"].get<std::string>()] = c["id"].get<uint32_t>();
    EXPECT_EQ(c["encoding"], "protobuf");
    EXPECT_FALSE(c["schema"].get<std::string>().empty());
  }
  ASSERT_TRUE(ids.count("/ball") && ids.count("/foxglove/scene") && ids.count("/cam0/calibration"));
  EXPECT_FALSE(hub_.Wants("ball"));  // nothing subscribed yet
  ws.text(true);
  ws.write(boost::asio::buffer(nlohmann::json{{"op", "subscribe"},
                                              {"subscriptions",
                                               {{{"id", 7}, {"channelId", ids["/ball"]}},
                                                {{"id", 8}, {"channelId", ids["/foxglove/scene"]}}}}}
                                   .dump()));
  for (int k = 0; k < 200 && !hub_.Wants("ball"); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_TRUE(hub_.Wants("ball"));
  EXPECT_FALSE(hub_.Wants("preview"));
  auto ball = std::make_shared<ttvision::v1::Envelope>();
  ball->mutable_ball()->set_timestamp_ns(1'234'567'890'123);
  ball->mutable_ball()->mutable_position()->set_x(0.5);
  hub_.Publish(ball);
  std::map<uint32_t, std::string> got;  // subscription id -> payload
  while (got.size() < 2) {
    beast::flat_buffer buffer;
    ws.read(buffer);
    const std::string data = beast::buffers_to_string(buffer.data());
    if (ws.got_text()) continue;
    ASSERT_GE(data.size(), 13u);
    ASSERT_EQ(data[0], 0x01);
    uint32_t sub = 0;
    uint64_t time = 0;
    for (int b = 0; b < 4; ++b) sub |= static_cast<uint32_t>(static_cast<unsigned char>(data[1 + b])) << (8 * b);
    for (int b = 0; b < 8; ++b) time |= static_cast<uint64_t>(static_cast<unsigned char>(data[5 + b])) << (8 * b);
    if (sub == 7) EXPECT_EQ(time, 1'234'567'890'123u);
    got[sub] = data.substr(13);
  }
  ttvision::v1::BallState state;
  ASSERT_TRUE(state.ParseFromString(got[7]));
  EXPECT_DOUBLE_EQ(state.position().x(), 0.5);
  EXPECT_FALSE(got[8].empty());  // a SceneUpdate (foxglove/foxglove_test.cc checks its content)
  // A bad message: a status answer, the connection stays.
  ws.write(boost::asio::buffer(std::string("{\"op\": \"subscribe\", \"subscriptions\": [{\"id\": 1, \"channelId\": 999}]}")));
  nlohmann::json status;
  do status = read_text();
  while (status["op"] != "status");
  EXPECT_EQ(status["level"], 2);
  EXPECT_NE(status["message"].get<std::string>().find("999"), std::string::npos);
  // More subscriptions than a client may hold: the rest refused with a status.
  nlohmann::json many = nlohmann::json::array();
  for (uint32_t id = 100; id < 100 + 1030; ++id) many.push_back({{"id", id}, {"channelId", ids["/stroke"]}});
  ws.write(boost::asio::buffer(nlohmann::json{{"op", "subscribe"}, {"subscriptions", many}}.dump()));
  do status = read_text();
  while (status["op"] != "status");
  EXPECT_NE(status["message"].get<std::string>().find("at most 1024"), std::string::npos);
  ws.write(boost::asio::buffer(nlohmann::json{{"op", "unsubscribe"}, {"subscriptionIds", {7, 8}}}.dump()));
  for (int k = 0; k < 200 && hub_.Wants("ball"); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_FALSE(hub_.Wants("ball"));
}

TEST_F(WebSocketTest, TheFoxgloveEndpointNeedsItsSubprotocol) {
  boost::asio::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
  tcp::resolver resolver(ioc);
  boost::asio::connect(ws.next_layer(), resolver.resolve("127.0.0.1", std::to_string(server_->port())));
  beast::error_code ec;
  websocket::response_type response;
  ws.handshake(response, "127.0.0.1", "/foxglove", ec);
  EXPECT_EQ(ec, websocket::error::upgrade_declined);  // a 400 that names the subprotocol
}

TEST_F(WebSocketTest, GarbageClosesThatClientOnly) {
  Client bad(server_->port());
  Client good(server_->port(), "/ws?topics=stroke");
  bad.Read();
  good.Read();
  WaitForClients(2);
  bad.ws.text(true);
  bad.ws.write(boost::asio::buffer(std::string("{\"topics\": 7}")));
  beast::flat_buffer buffer;
  beast::error_code ec;
  bad.ws.read(buffer, ec);
  EXPECT_EQ(ec, websocket::error::closed);
  EXPECT_EQ(bad.ws.reason().code, websocket::close_code::policy_error);
  WaitForClients(1);
  auto stroke = std::make_shared<ttvision::v1::Envelope>();
  stroke->mutable_stroke()->set_frame(42);
  hub_.Publish(stroke);
  EXPECT_EQ(good.Read().stroke().frame(), 42u);
}

}  // namespace
}  // namespace ttv::net
