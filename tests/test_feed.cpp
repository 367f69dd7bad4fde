// The external vehicles' feed (model/uav/feed/, docs/feed.md): every kind of bad line a vehicle
// can send is refused with the reason and changes nothing, and a live run that was sent all of
// them, by vehicles that flood, disconnect and overrun the line limit, completes, says what it
// dropped, marks the broken vehicles lost, and has the results of the replay of its recording.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <thread>

#include <nlohmann/json.hpp>

#include "test_support.hpp"
#include "test_uav_support.hpp"
#include "uav/actors/abs.hpp"
#include "uav/feed/feed_protocol.hpp"
#include "uav/feed/feed_server.hpp"
#include "uavwarp/string_literal.hpp"

namespace {

using namespace uavtest;
namespace feed = uavwarp::uav::feed;
using nlohmann::json;

Config feed_config(const std::vector<std::string>& overrides = {}) {
  Config c = Config::load(std::string(UAVWARP_SOURCE_DIR) + "/configs/feed.toml");
  for (const auto& o : overrides) c.set(o);
  return c;
}

Scenario feed_scenario() {
  Config c = feed_config();
  read_run_options(c);
  c.require_string("model");
  return make_scenario(read_params(c), 1, "feed.toml");
}

std::string why(const std::variant<feed::Inbound, feed::Rejected>& r) {
  const auto* x = std::get_if<feed::Rejected>(&r);
  return x != nullptr ? x->why : std::string();
}

TEST(FeedProtocol, EveryBadLineIsRefusedWithItsReason) {
  const Scenario sc = feed_scenario();
  auto parse = [&](std::string_view line, bool hello = true, double last = -1e300) {
    return why(feed::parse_line(line, sc, hello, last));
  };
  EXPECT_EQ(parse("{\"type\": \"state\", "), "malformed JSON");
  EXPECT_EQ(parse("[1, 2]"), "not a JSON object");
  EXPECT_EQ(parse("{\"time\": 1}"), "missing field 'type'");
  EXPECT_EQ(parse("{\"type\": \"jump\"}"), "unknown message type 'jump'");
  EXPECT_EQ(parse("{\"type\": \"state\", \"time\": 1, \"pos\": [1, 1, 1]}", false),
            "'state' before hello");
  EXPECT_EQ(parse("{\"type\": \"hello\", \"v\": 1, \"id\": \"a\"}"), "a second hello");
  EXPECT_NE(parse("{\"type\": \"hello\", \"v\": 2, \"id\": \"a\"}", false).find("'v' must be 1"),
            std::string::npos);
  EXPECT_NE(parse("{\"type\": \"hello\", \"v\": 1}", false).find("'id'"), std::string::npos);
  EXPECT_EQ(parse("{\"type\": \"hello\", \"v\": 1, \"id\": \"a\", \"colour\": \"red\"}", false),
            "unknown field 'colour' in hello");
  EXPECT_EQ(parse("{\"type\": \"state\", \"time\": 1, \"pos\": [1, 1, 1], \"speed\": 3}"),
            "unknown field 'speed' in state");
  EXPECT_NE(parse("{\"type\": \"state\", \"time\": 1, \"pos\": [70000, 1, 1]}")
                .find("outside the simulation area"),
            std::string::npos);
  EXPECT_NE(parse("{\"type\": \"state\", \"time\": 1, \"pos\": [1, 1, -5]}")
                .find("outside the simulation area"),
            std::string::npos);
  EXPECT_NE(parse("{\"type\": \"state\", \"time\": 4, \"pos\": [1, 1, 1]}", true, 5.0)
                .find("before the last state's"),
            std::string::npos);
  EXPECT_NE(parse("{\"type\": \"state\", \"time\": 1, \"pos\": [1, 1]}").find("'pos'"),
            std::string::npos);
  EXPECT_NE(parse("{\"type\": \"state\", \"time\": 1, \"pos\": [1, 1, 1], \"mode\": \"diving\"}")
                .find("'mode'"),
            std::string::npos);
  EXPECT_NE(parse("{\"type\": \"state\", \"pos\": [1, 1, 1]}").find("'time'"), std::string::npos);
  EXPECT_NE(parse("{\"type\": \"radio\", \"kind\": \"gossip\"}").find("not a radio kind"),
            std::string::npos);
  json many = {{"type", "radio"}, {"kind", "found"}, {"items", json::array()}};
  for (int i = 0; i < 9; ++i) many["items"].push_back({{"id", i}});
  EXPECT_NE(parse(many.dump()).find("at most 8"), std::string::npos);
  EXPECT_NE(parse("{\"type\": \"radio\", \"kind\": \"found\", \"items\": [{\"id\": -1}]}")
                .find("target index"),
            std::string::npos);
  EXPECT_EQ(parse("{\"type\": \"bye\", \"now\": true}"), "unknown field 'now' in bye");
  EXPECT_EQ(parse(std::string(feed::kMaxLine + 1, ' ')), "line longer than 64 KiB");
}

TEST(FeedProtocol, GoodLinesBecomeTheirInputs) {
  const Scenario sc = feed_scenario();
  const auto h = feed::parse_line(
      "{\"type\":\"hello\",\"v\":1,\"id\":\"scout\",\"kind\":\"quad\",\"capabilities\":[\"state\"]"
      "}",
      sc, false, -1e300);
  ASSERT_TRUE(std::holds_alternative<feed::Inbound>(h)) << why(h);
  EXPECT_EQ(std::get<feed::Hello>(std::get<feed::Inbound>(h)).id, "scout");

  const auto s = feed::parse_line(
      "{\"type\":\"state\",\"time\":12.5,\"pos\":[30000,5000,4000],\"vel\":[0,150],"
      "\"heading\":1.5,\"mode\":\"holding\"}",
      sc, true, 12.5);  // the same time as the last state is not going back
  ASSERT_TRUE(std::holds_alternative<feed::Inbound>(s)) << why(s);
  const FeedState& st = std::get<FeedState>(std::get<feed::Inbound>(s));
  EXPECT_EQ(st.time, 12.5);
  EXPECT_EQ(st.pos.x, 30000);
  EXPECT_EQ(st.pos.z, 4000);
  EXPECT_EQ(st.vy, 150.0f);
  EXPECT_EQ(st.mode, VehicleMode::holding);

  const auto r = feed::parse_line(
      "{\"type\":\"radio\",\"kind\":\"found\",\"dest\":null,\"items\":[{\"id\":3,\"x\":1,\"y\":2,"
      "\"value\":9,\"cost\":4}]}",
      sc, true, 0);
  ASSERT_TRUE(std::holds_alternative<feed::Inbound>(r)) << why(r);
  const RadioPayload& p = std::get<FeedRadio>(std::get<feed::Inbound>(r)).payload;
  EXPECT_EQ(p.kind, RadioKind::found);
  EXPECT_EQ(p.dest, kBroadcast);
  ASSERT_EQ(p.count, 1);
  EXPECT_EQ(p.items[0].id, 3u);
  EXPECT_EQ(p.items[0].value, 9.0f);

  const auto q = feed::parse_line("{\"type\":\"request\",\"what\":\"takeoff\"}", sc, true, 0);
  ASSERT_TRUE(std::holds_alternative<feed::Inbound>(q)) << why(q);
  EXPECT_EQ(std::get<FeedRequest>(std::get<feed::Inbound>(q)).what, FeedAsk::takeoff);
  EXPECT_NE(
      why(feed::parse_line("{\"type\":\"request\",\"what\":\"fuel\"}", sc, true, 0)).find("'what'"),
      std::string::npos);

  EXPECT_TRUE(std::holds_alternative<feed::Bye>(
      std::get<feed::Inbound>(feed::parse_line("{\"type\":\"bye\"}", sc, true, 0))));
}

TEST(FeedProtocol, WhatAVehicleIsSentReadsAsJson) {
  const Scenario sc = feed_scenario();
  SensorReport r;
  r.obs_time = 41;
  r.count = 2;
  r.contacts[0] = {ObjectKind::uav, 2, 100, 200, 4000, 150, 0, 0, 0};
  r.contacts[1] = {ObjectKind::target, 5, 300, 400, 0, 0, 0, 77, 0};
  const FeedOutHeader h{1, FeedOutKind::report};
  const json j =
      json::parse(feed::format_record(42, h, {reinterpret_cast<const std::byte*>(&r), sizeof r}));
  EXPECT_EQ(j["type"], "report");
  EXPECT_EQ(j["time"], 42.0);
  EXPECT_EQ(j["obs_time"], 41.0);
  ASSERT_EQ(j["contacts"].size(), 2u);
  EXPECT_EQ(j["contacts"][0]["kind"], "uav");
  EXPECT_EQ(j["contacts"][1]["kind"], "target");
  EXPECT_EQ(j["contacts"][1]["value"], 77.0);

  RadioPayload p;
  p.kind = RadioKind::resolve;
  p.sender = 3;
  p.subject = 1;
  const json k =
      json::parse(feed::format_record(43, FeedOutHeader{0, FeedOutKind::radio},
                                      {reinterpret_cast<const std::byte*>(&p), sizeof p}));
  EXPECT_EQ(k["type"], "radio");
  EXPECT_EQ(k["kind"], "resolve");
  EXPECT_EQ(k["from"], 3);
  EXPECT_TRUE(k["dest"].is_null());

  RouteReply route;
  route.total = 20;
  route.offset = 16;
  route.count = 2;
  route.waypoints[0] = {10, 20};
  route.waypoints[1] = {30, 40};
  const json rt =
      json::parse(feed::format_record(44, FeedOutHeader{0, FeedOutKind::route},
                                      {reinterpret_cast<const std::byte*>(&route), sizeof route}));
  EXPECT_EQ(rt["type"], "route");
  EXPECT_EQ(rt["total"], 20);
  EXPECT_EQ(rt["offset"], 16);
  EXPECT_EQ(rt["waypoints"], json::parse("[[10.0, 20.0], [30.0, 40.0]]"));
  const FeedClearance clear{FeedAsk::landing, 5};
  const json cl =
      json::parse(feed::format_record(45, FeedOutHeader{0, FeedOutKind::clearance},
                                      {reinterpret_cast<const std::byte*>(&clear), sizeof clear}));
  EXPECT_EQ(cl["type"], "clearance");
  EXPECT_EQ(cl["what"], "landing");

  const json w = json::parse(feed::format_welcome(sc, 1));
  EXPECT_EQ(w["type"], "welcome");
  EXPECT_EQ(w["uav"], sc.layout.uavs + 1);  // after the scenario's own UAVs
}

// ---- a live run under attack ----

// A TCP client of the feed, blocking, for the test's threads.
class Client {
 public:
  explicit Client(std::uint16_t port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    ok_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    timeval tv{0, 200'000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~Client() { close(); }
  bool ok() const { return ok_; }
  void send(const std::string& s) {
    [[maybe_unused]] auto n = ::send(fd_, s.data(), s.size(), MSG_NOSIGNAL);
  }
  void line(const std::string& s) { send(s + "\n"); }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  // Every line received until `until` returns true for one, the peer closes, or `seconds`.
  std::vector<json> read(double seconds, const std::function<bool(const json&)>& until = {}) {
    std::vector<json> out;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      char buf[8192];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n == 0) break;
      if (n < 0) continue;  // the receive timeout
      buf_.append(buf, static_cast<std::size_t>(n));
      for (std::size_t nl; (nl = buf_.find('\n')) != std::string::npos;) {
        out.push_back(json::parse(buf_.substr(0, nl)));
        buf_.erase(0, nl + 1);
        if (until && until(out.back())) return out;
      }
    }
    return out;
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
  std::string buf_;
};

std::string state_line(double t, double x) {
  return json{{"type", "state"}, {"time", t}, {"pos", {x, 6000.0, 3000.0}}}.dump();
}
std::string hello_line(const std::string& id) {
  return json{{"type", "hello"}, {"v", 1}, {"id", id}}.dump();
}
std::size_t count_errors(const std::vector<json>& lines) {
  std::size_t n = 0;
  for (const json& j : lines) n += j["type"] == "error" ? 1 : 0;
  return n;
}

TEST(FeedServer, HostileVehiclesNeitherStopTheRunNorChangeItsReplay) {
  uwtest::TempDir dir;
  Config c = feed_config({"feed.listen=\"127.0.0.1:0\"", "feed.max_rate=50.0", "run.realtime=20.0",
                          "run.end_time=80.0"});
  RunOptions o = read_run_options(c);
  auto made = models::make_model(c, o);
  c.check_unknown();
  auto& model = dynamic_cast<UavModel&>(*made);
  model.open_outputs(dir.str());
  ASSERT_NE(model.feed_server(), nullptr);
  const std::uint16_t port = model.feed_server()->port();

  std::vector<json> said_to_a, said_to_late, said_to_early;
  std::thread vehicles([&] {
    Client early(port);  // talks before saying hello
    early.line(state_line(0, 30000));
    said_to_early = early.read(1.0, [](const json& j) { return j["type"] == "error"; });

    Client a(port);
    a.line(hello_line("a"));
    a.read(2.0, [](const json& j) { return j["type"] == "welcome"; });
    for (int i = 1; i <= 10; ++i) {
      a.line(state_line(i, 30000 + 100 * i));
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
    }
    a.line("{\"type\": \"state\", \"time\": ");                                   // malformed
    a.line("{\"type\": \"state\", \"time\": 20, \"pos\": [1, 1, 1], \"x\": 1}");  // unknown field
    a.line(state_line(21, 900000));                                               // out of the area
    a.line(state_line(3, 30000));                                                 // back in time
    a.line("{\"type\": \"teleport\"}");                                           // unknown type
    said_to_a = a.read(1.0);
    std::string flood;
    for (int i = 0; i < 2000; ++i) flood += state_line(30 + i * 1e-3, 31000) + "\n";
    a.send(flood);  // far past feed.max_rate = 50 a second
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    a.close();  // no bye: lost

    Client b(port);  // the second slot, then a line that never ends
    b.line(hello_line("b"));
    b.read(2.0, [](const json& j) { return j["type"] == "welcome"; });
    b.send(std::string(70 * 1024, 'x'));
    b.read(2.0);  // until the server cuts it off

    Client late(port);  // both slots are gone
    late.line(hello_line("late"));
    said_to_late = late.read(2.0, [](const json& j) { return j["type"] == "error"; });
  });
  RunStats live;
  try {
    live = uavwarp::run(model, o);
  } catch (...) {
    vehicles.join();
    throw;
  }
  vehicles.join();
  model.after_run(live);

  EXPECT_EQ(count_errors(said_to_early), 1u);
  EXPECT_EQ(count_errors(said_to_a), 5u);  // one for each bad line, each dropped
  ASSERT_EQ(count_errors(said_to_late), 1u);
  EXPECT_NE(said_to_late.back()["message"].get<std::string>().find("no free vehicle slot"),
            std::string::npos);
  EXPECT_EQ(model.feed_server()->lost(), 2u);
  EXPECT_GT(model.feed_server()->dropped(), 1000u);  // the flood, less one second's worth
  const json metrics = json::parse(read_text(dir.str() + "/metrics.json"));
  const json& ext = metrics["external_vehicles"];
  EXPECT_EQ(ext["connected"], 2);
  EXPECT_EQ(ext["lost"], 2);
  EXPECT_EQ(ext["failed_at_abs"], 2);  // the ABS was told, as of a failed UAV
  EXPECT_GE(ext["states"].get<int>(), 10);

  // The recording holds what entered the run, so its replay has the run's results.
  Config r = feed_config({"feed.replay=" + uavwarp::string_literal(dir.str() + "/feed.jsonl"),
                          "run.end_time=80.0", "kernel.mode=\"sequential\""});
  const RunOutput replay = run_config(std::move(r));
  EXPECT_EQ(replay.stats.fingerprint, live.fingerprint);
  EXPECT_EQ(replay.files.at("metrics.json"), read_text(dir.str() + "/metrics.json"));
  EXPECT_EQ(replay.files.at("targets.csv"), read_text(dir.str() + "/targets.csv"));
}

TEST(FeedConfig, BadFeedKeysAreRefusedNamingTheKey) {
  auto refused = [](const std::vector<std::string>& overrides) {
    try {
      Config c = feed_config(overrides);
      RunOptions o = read_run_options(c);
      models::make_model(c, o);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(
      refused({"feed.listen=\"10.1.2.3:7600\"", "run.realtime=1.0"}).find("not a loopback address"),
      std::string::npos);
  EXPECT_EQ(refused({"feed.listen=\"10.1.2.3:0\"", "feed.allow_remote=true", "run.realtime=1.0"}),
            "");
  EXPECT_NE(refused({"feed.listen=\"127.0.0.1\"", "run.realtime=1.0"}).find("HOST:PORT"),
            std::string::npos);
  // A port alone listens on loopback.
  EXPECT_EQ(refused({"feed.listen=\"7600\"", "run.realtime=1.0"}), "");
  EXPECT_EQ(refused({"feed.listen=\":7600\"", "run.realtime=1.0"}), "");
  {
    Config c = feed_config({"feed.listen=\"7600\"", "run.realtime=1.0"});
    read_run_options(c);
    c.require_string("model");
    EXPECT_EQ(read_params(c).feed.host, "127.0.0.1");
  }
  EXPECT_NE(refused({"feed.listen=\"127.0.0.1:99999\"", "run.realtime=1.0"}).find("port"),
            std::string::npos);
  EXPECT_NE(refused({"feed.listen=\"example.org:80\"", "run.realtime=1.0"}).find("IPv4"),
            std::string::npos);
  EXPECT_NE(refused({"feed.listen=\"127.0.0.1:0\""}).find("paced run"), std::string::npos);
  EXPECT_NE(refused({"feed.listen=\"127.0.0.1:0\"", "feed.vehicles=0", "run.realtime=1.0"})
                .find("feed.vehicles"),
            std::string::npos);
  EXPECT_NE(refused({"feed.replay=\"/nonexistent/feed.jsonl\""}).find("/nonexistent/feed.jsonl"),
            std::string::npos);
}

TEST(FeedReplay, ABrokenRecordingIsRefusedNamingTheLine) {
  uwtest::TempDir dir;
  const std::string path = dir.str() + "/feed.jsonl";
  auto refused = [&](const std::string& text) {
    std::ofstream(path) << text;
    try {
      Config c = feed_config({"feed.replay=" + uavwarp::string_literal(path)});
      RunOptions o = read_run_options(c);
      models::make_model(c, o);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string hello =
      "{\"seq\":0,\"t\":1,\"vehicle\":0,\"msg\":{\"type\":\"hello\",\"v\":1,\"id\":\"a\"}}\n";
  EXPECT_EQ(refused(hello), "");
  EXPECT_NE(refused(hello + "{\"seq\":0,\"t\":2,\"vehicle\":0,\"msg\":{\"type\":\"bye\"}}\n")
                .find(path + ":2: field 'seq'"),
            std::string::npos);
  EXPECT_NE(refused(hello + "{\"seq\":1,\"t\":0.5,\"vehicle\":0,\"msg\":{\"type\":\"bye\"}}\n")
                .find(":2: field 't'"),
            std::string::npos);
  EXPECT_NE(refused(hello + "{\"seq\":1,\"t\":2,\"vehicle\":7,\"msg\":{\"type\":\"bye\"}}\n")
                .find(":2: field 'vehicle'"),
            std::string::npos);
  EXPECT_NE(refused("{\"seq\":0,\"t\":1,\"vehicle\":0,\"msg\":{\"type\":\"bye\"}}\n")
                .find(":1: field 'msg': 'bye' before hello"),
            std::string::npos);
  EXPECT_NE(refused(hello + "not json\n").find(":2: not a JSON object"), std::string::npos);
}

}  // namespace

namespace {

// The ABS handles a lost external vehicle as a failed UAV: it counts it, and a runway slot the
// vehicle still holds is given back, unless the runway was promised to someone after it.
TEST(FeedAbs, ALostVehicleIsAFailedUavAndItsSlotIsGivenBack) {
  const Scenario sc = feed_scenario();
  const std::uint32_t ext = sc.layout.external_uav_index(0);
  auto takeoff_at = [](const Driver& d, std::size_t from) {
    return d.engine().sent[from].delay;  // the clearance arrives one slice after the slot
  };
  {
    AbsActor abs(sc);
    abs.id_ = sc.layout.abs();
    Driver d(abs, sc.layout.actors());
    d.deliver(3.0, sc.layout.uav(0), TakeoffRequest{0, 0});         // slot 3, runway free from 13
    d.deliver(4.0, sc.layout.external(0), TakeoffRequest{ext, 0});  // slot 13
    d.deliver(5.0, sc.layout.external(0), VehicleLost{ext, 0});
    EXPECT_EQ(abs.state.failed, 1u);
    EXPECT_EQ(abs.state.slots_released, 1u);
    const std::size_t m = d.mark();
    d.deliver(6.0, sc.layout.uav(1), TakeoffRequest{1, 0});
    EXPECT_DOUBLE_EQ(6.0 + takeoff_at(d, m), 14.0);  // the lost vehicle's slot, 13
  }
  {
    AbsActor abs(sc);
    abs.id_ = sc.layout.abs();
    Driver d(abs, sc.layout.actors());
    d.deliver(3.0, sc.layout.uav(0), TakeoffRequest{0, 0});         // slot 3
    d.deliver(4.0, sc.layout.external(0), TakeoffRequest{ext, 0});  // slot 13
    d.deliver(4.5, sc.layout.uav(1), TakeoffRequest{1, 0});         // slot 23: after it
    d.deliver(5.0, sc.layout.external(0), VehicleLost{ext, 0});
    EXPECT_EQ(abs.state.failed, 1u);
    EXPECT_EQ(abs.state.slots_released, 0u);  // giving 13 back would let a slot overlap 23's
    const std::size_t m = d.mark();
    d.deliver(6.0, sc.layout.uav(2), TakeoffRequest{2, 0});
    EXPECT_DOUBLE_EQ(6.0 + takeoff_at(d, m), 34.0);
  }
}

}  // namespace
