#include "uav/feed/feed_replay.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include <nlohmann/json.hpp>

#include "uav/feed/feed_protocol.hpp"
#include "uavwarp/config.hpp"
#include "uavwarp/external.hpp"
#include "uavwarp/message.hpp"

namespace uavwarp::uav::feed {
namespace {

template <class M>
PendingEvent input(double t, std::uint64_t seq, ActorId dst, const M& m) {
  PendingEvent e{EventKey{t, 0, kExternalSender, seq}, dst, M::kType, message_digest(m), {}};
  e.payload.resize(sizeof(M));
  std::memcpy(e.payload.data(), &m, sizeof(M));
  return e;
}

}  // namespace

std::vector<PendingEvent> read_recording(const std::string& path, const Scenario& sc) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot read the feed recording (feed.replay)");
  const std::uint32_t vehicles = sc.layout.externals;
  std::vector<bool> hello(vehicles, false);
  std::vector<double> last(vehicles, -std::numeric_limits<double>::infinity());
  std::vector<PendingEvent> out;
  std::string line;
  double prev_t = 0;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    auto bad = [&](const std::string& why) {
      return ConfigError(path + ":" + std::to_string(n) + ": " + why);
    };
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw bad("not a JSON object");
    for (const char* key : {"seq", "t", "vehicle", "msg"})
      if (!j.contains(key)) throw bad(std::string("missing field '") + key + "'");
    if (!j["seq"].is_number_unsigned() || j["seq"].get<std::uint64_t>() != out.size())
      throw bad("field 'seq' must be " + std::to_string(out.size()) +
                " (the inputs in the order they were given)");
    if (!j["t"].is_number() || !std::isfinite(j["t"].get<double>()) ||
        j["t"].get<double>() < prev_t)
      throw bad("field 't' must be a time no earlier than the line before's");
    if (!j["vehicle"].is_number_unsigned() || j["vehicle"].get<std::uint64_t>() >= vehicles)
      throw bad("field 'vehicle' must be a slot below feed.vehicles = " + std::to_string(vehicles));
    const double t = j["t"].get<double>();
    prev_t = t;
    const auto v = j["vehicle"].get<std::uint32_t>();
    const std::uint64_t seq = out.size();
    const ActorId dst = sc.layout.external(v);
    const nlohmann::json& msg = j["msg"];
    const std::string type = msg.is_object() && msg.contains("type") && msg["type"].is_string()
                                 ? msg["type"].get<std::string>()
                                 : "";
    if (type == "lost") {
      out.push_back(input(t, seq, dst, FeedLeave{1, 0}));
      continue;
    }
    const auto parsed = parse_message(msg, sc, hello[v], last[v]);
    if (const auto* r = std::get_if<Rejected>(&parsed)) throw bad("field 'msg': " + r->why);
    const Inbound& m = std::get<Inbound>(parsed);
    if (std::get_if<Hello>(&m) != nullptr) {
      hello[v] = true;
      out.push_back(input(t, seq, dst, FeedHello{v, 0}));
    } else if (const auto* s = std::get_if<FeedState>(&m)) {
      last[v] = s->time;
      out.push_back(input(t, seq, dst, *s));
    } else if (const auto* r = std::get_if<FeedRadio>(&m)) {
      out.push_back(input(t, seq, dst, *r));
    } else if (const auto* q = std::get_if<FeedRequest>(&m)) {
      out.push_back(input(t, seq, dst, *q));
    } else {
      out.push_back(input(t, seq, dst, FeedLeave{0, 0}));
    }
  }
  return out;
}

}  // namespace uavwarp::uav::feed
