#include "uav/feed/feed_protocol.hpp"

#include <cmath>
#include <cstring>
#include <initializer_list>

namespace uavwarp::uav::feed {
namespace {

using nlohmann::json;

// A field that is not one of `allowed`, if any.
std::optional<std::string> unknown_field(const json& j,
                                         std::initializer_list<const char*> allowed) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) return it.key();
  }
  return std::nullopt;
}

bool finite_number(const json& v) {
  return v.is_number() && std::isfinite(v.get<double>());
}

// A finite number field (absent: `def`, or an error when def is empty).
std::variant<double, Rejected> number(const json& j, const char* key, std::optional<double> def) {
  const auto it = j.find(key);
  if (it == j.end()) {
    if (def) return *def;
    return Rejected{std::string("missing field '") + key + "'"};
  }
  if (!finite_number(*it))
    return Rejected{std::string("field '") + key + "' is not a finite number"};
  return it->get<double>();
}

std::variant<RadioKind, Rejected> radio_kind(const json& v) {
  if (v.is_string())
    for (int k = 1; k < static_cast<int>(RadioKind::kinds); ++k)
      if (radio_kind_name(static_cast<RadioKind>(k)) == v.get<std::string>())
        return static_cast<RadioKind>(k);
  return Rejected{
      "field 'kind' is not a radio kind (found, resolve, cfp, bid, award, reject, "
      "report, secede, revoke, exchange)"};
}

std::variant<Inbound, Rejected> parse_hello(const json& j, bool hello_seen) {
  if (hello_seen) return Rejected{"a second hello"};
  if (auto f = unknown_field(j, {"type", "v", "id", "kind", "capabilities"}))
    return Rejected{"unknown field '" + *f + "' in hello"};
  const auto v = j.find("v");
  if (v == j.end() || !v->is_number_integer() || v->get<int>() != kVersion)
    return Rejected{"hello: field 'v' must be " + std::to_string(kVersion) +
                    " (this server speaks version " + std::to_string(kVersion) + ")"};
  const auto id = j.find("id");
  if (id == j.end() || !id->is_string() || id->get<std::string>().empty() ||
      id->get<std::string>().size() > 64)
    return Rejected{"hello: field 'id' must be a string of 1 to 64 characters"};
  Hello h{id->get<std::string>(), "unknown"};
  if (const auto k = j.find("kind"); k != j.end()) {
    if (!k->is_string() || k->get<std::string>().size() > 64)
      return Rejected{"hello: field 'kind' must be a string of up to 64 characters"};
    h.kind = k->get<std::string>();
  }
  if (const auto c = j.find("capabilities"); c != j.end()) {
    if (!c->is_array()) return Rejected{"hello: field 'capabilities' must be an array of strings"};
    for (const json& x : *c)
      if (!x.is_string())
        return Rejected{"hello: field 'capabilities' must be an array of strings"};
  }
  return Inbound{h};
}

std::variant<Inbound, Rejected> parse_state(const json& j, const Scenario& sc, double last_time) {
  if (auto f = unknown_field(j, {"type", "time", "pos", "vel", "heading", "mode"}))
    return Rejected{"unknown field '" + *f + "' in state"};
  FeedState s;
  const auto t = number(j, "time", std::nullopt);
  if (auto* r = std::get_if<Rejected>(&t)) return *r;
  s.time = std::get<double>(t);
  if (s.time < last_time)
    return Rejected{"state: time " + std::to_string(s.time) + " is before the last state's (" +
                    std::to_string(last_time) + ")"};
  const auto pos = j.find("pos");
  if (pos == j.end() || !pos->is_array() || pos->size() != 3 || !finite_number((*pos)[0]) ||
      !finite_number((*pos)[1]) || !finite_number((*pos)[2]))
    return Rejected{"state: field 'pos' must be [x, y, z] in feet"};
  s.pos = {(*pos)[0].get<double>(), (*pos)[1].get<double>(), (*pos)[2].get<double>()};
  const Vec3 size = sc.p.area.size;
  if (s.pos.x < 0 || s.pos.x > size.x || s.pos.y < 0 || s.pos.y > size.y || s.pos.z < 0 ||
      s.pos.z > size.z)
    return Rejected{"state: position outside the simulation area (0..." + std::to_string(size.x) +
                    ", 0..." + std::to_string(size.y) + ", 0..." + std::to_string(size.z) + ")"};
  if (const auto v = j.find("vel"); v != j.end()) {
    if (!v->is_array() || v->size() != 2 || !finite_number((*v)[0]) || !finite_number((*v)[1]))
      return Rejected{"state: field 'vel' must be [vx, vy] in feet per second"};
    s.vx = static_cast<float>((*v)[0].get<double>());
    s.vy = static_cast<float>((*v)[1].get<double>());
  }
  const auto h = number(j, "heading", 0.0);
  if (auto* r = std::get_if<Rejected>(&h)) return *r;
  s.heading = static_cast<float>(std::get<double>(h));
  if (const auto m = j.find("mode"); m != j.end()) {
    const std::string w = m->is_string() ? m->get<std::string>() : "";
    if (w == "mission")
      s.mode = VehicleMode::mission;
    else if (w == "holding")
      s.mode = VehicleMode::holding;
    else if (w == "landed")
      s.mode = VehicleMode::landed;
    else
      return Rejected{"state: field 'mode' must be \"mission\", \"holding\" or \"landed\""};
  }
  return Inbound{s};
}

std::variant<Inbound, Rejected> parse_radio(const json& j) {
  if (auto f = unknown_field(j, {"type", "kind", "dest", "subject", "items"}))
    return Rejected{"unknown field '" + *f + "' in radio"};
  FeedRadio r;
  RadioPayload& p = r.payload;
  const auto k = j.find("kind");
  if (k == j.end()) return Rejected{"radio: missing field 'kind'"};
  const auto kind = radio_kind(*k);
  if (auto* e = std::get_if<Rejected>(&kind)) return Rejected{"radio: " + e->why};
  p.kind = std::get<RadioKind>(kind);
  auto uint_field = [&](const char* key, std::uint32_t& out) -> std::optional<Rejected> {
    const auto it = j.find(key);
    if (it == j.end() || it->is_null()) return std::nullopt;
    if (!it->is_number_unsigned() || it->get<std::uint64_t>() >= kBroadcast)
      return Rejected{std::string("radio: field '") + key + "' must be a UAV index or null"};
    out = it->get<std::uint32_t>();
    return std::nullopt;
  };
  if (auto e = uint_field("dest", p.dest)) return *e;
  if (auto e = uint_field("subject", p.subject)) return *e;
  const auto items = j.find("items");
  if (items != j.end()) {
    if (!items->is_array() || items->size() > kMaxRadioItems)
      return Rejected{"radio: field 'items' must be an array of at most " +
                      std::to_string(kMaxRadioItems) + " targets"};
    for (const json& it : *items) {
      if (!it.is_object()) return Rejected{"radio: each item must be an object"};
      if (auto f = unknown_field(it, {"id", "x", "y", "vx", "vy", "value", "cost"}))
        return Rejected{"radio: unknown field '" + *f + "' in an item"};
      const auto id = it.find("id");
      if (id == it.end() || !id->is_number_unsigned() || id->get<std::uint64_t>() >= kBroadcast)
        return Rejected{"radio: an item's 'id' must be a target index"};
      TargetInfo& t = p.items[p.count++];
      t.id = id->get<std::uint32_t>();
      float* fields[] = {&t.x, &t.y, &t.vx, &t.vy, &t.value, &t.cost};
      const char* names[] = {"x", "y", "vx", "vy", "value", "cost"};
      for (int f = 0; f < 6; ++f) {
        const auto v = number(it, names[f], 0.0);
        if (auto* e = std::get_if<Rejected>(&v)) return Rejected{"radio: an item's " + e->why};
        *fields[f] = static_cast<float>(std::get<double>(v));
      }
    }
  }
  return Inbound{r};
}

}  // namespace

std::variant<Inbound, Rejected> parse_message(const json& j, const Scenario& sc, bool hello_seen,
                                              double last_time) {
  if (!j.is_object()) return Rejected{"not a JSON object"};
  const auto type = j.find("type");
  if (type == j.end() || !type->is_string()) return Rejected{"missing field 'type'"};
  const std::string t = type->get<std::string>();
  if (t == "hello") return parse_hello(j, hello_seen);
  if (!hello_seen) return Rejected{"'" + t + "' before hello"};
  if (t == "state") return parse_state(j, sc, last_time);
  if (t == "radio") return parse_radio(j);
  if (t == "request") {
    if (auto f = unknown_field(j, {"type", "what"}))
      return Rejected{"unknown field '" + *f + "' in request"};
    const auto w = j.find("what");
    const std::string what = w != j.end() && w->is_string() ? w->get<std::string>() : "";
    FeedRequest r;
    if (what == "route")
      r.what = FeedAsk::route;
    else if (what == "takeoff")
      r.what = FeedAsk::takeoff;
    else if (what == "landing")
      r.what = FeedAsk::landing;
    else
      return Rejected{"request: field 'what' must be \"route\", \"takeoff\" or \"landing\""};
    return Inbound{r};
  }
  if (t == "bye") {
    if (auto f = unknown_field(j, {"type"})) return Rejected{"unknown field '" + *f + "' in bye"};
    return Inbound{Bye{}};
  }
  return Rejected{"unknown message type '" + t + "'"};
}

std::variant<Inbound, Rejected> parse_line(std::string_view line, const Scenario& sc,
                                           bool hello_seen, double last_time) {
  if (line.size() > kMaxLine) return Rejected{"line longer than 64 KiB"};
  json j = json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return Rejected{"malformed JSON"};
  return parse_message(j, sc, hello_seen, last_time);
}

namespace {

const char* object_kind(ObjectKind k) {
  switch (k) {
    case ObjectKind::uav:
      return "uav";
    case ObjectKind::target:
      return "target";
    case ObjectKind::tower:
      return "tower";
    case ObjectKind::aircraft:
      return "aircraft";
  }
  return "?";
}

json payload_json(const RadioPayload& p) {
  json j{{"kind", std::string(radio_kind_name(p.kind))},
         {"from", p.sender},
         {"seq", p.seq},
         {"dest", p.dest == kBroadcast ? json(nullptr) : json(p.dest)},
         {"subject", p.subject}};
  json items = json::array();
  for (std::uint8_t i = 0; i < p.count && i < kMaxRadioItems; ++i) {
    const TargetInfo& t = p.items[i];
    items.push_back({{"id", t.id},
                     {"x", t.x},
                     {"y", t.y},
                     {"vx", t.vx},
                     {"vy", t.vy},
                     {"value", t.value},
                     {"cost", t.cost}});
  }
  j["items"] = std::move(items);
  return j;
}

}  // namespace

std::string format_record(double time, const FeedOutHeader& h, std::span<const std::byte> body) {
  json j;
  if (h.kind == FeedOutKind::report && body.size() == sizeof(SensorReport)) {
    SensorReport r;
    std::memcpy(&r, body.data(), sizeof r);
    j = {{"type", "report"}, {"time", time}, {"obs_time", r.obs_time}, {"dropped", r.dropped}};
    json contacts = json::array();
    for (std::uint16_t i = 0; i < r.count && i < kMaxContacts; ++i) {
      const Contact& c = r.contacts[i];
      contacts.push_back({{"kind", object_kind(c.kind)},
                          {"id", c.id},
                          {"pos", {c.x, c.y, c.z}},
                          {"vel", {c.vx, c.vy}},
                          {"value", c.value}});
    }
    j["contacts"] = std::move(contacts);
  } else if (h.kind == FeedOutKind::radio && body.size() == sizeof(RadioPayload)) {
    RadioPayload p;
    std::memcpy(&p, body.data(), sizeof p);
    j = {{"type", "radio"}, {"time", time}};
    j.update(payload_json(p));
  } else if (h.kind == FeedOutKind::route && body.size() == sizeof(RouteReply)) {
    RouteReply r;
    std::memcpy(&r, body.data(), sizeof r);
    json points = json::array();
    for (std::uint16_t i = 0; i < r.count && i < kRouteChunk; ++i)
      points.push_back({r.waypoints[i].x, r.waypoints[i].y});
    j = {{"type", "route"},
         {"time", time},
         {"total", r.total},
         {"offset", r.offset},
         {"waypoints", points}};
  } else if (h.kind == FeedOutKind::clearance && body.size() == sizeof(FeedClearance)) {
    FeedClearance c;
    std::memcpy(&c, body.data(), sizeof c);
    j = {{"type", "clearance"},
         {"time", time},
         {"what", c.what == FeedAsk::takeoff ? "takeoff" : "landing"}};
  } else {
    j = {{"type", "error"}, {"message", "internal: an unreadable record"}};
  }
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string format_welcome(const Scenario& sc, std::uint32_t vehicle) {
  const json j{{"type", "welcome"},
               {"v", kVersion},
               {"vehicle", vehicle},
               {"uav", sc.layout.external_uav_index(vehicle)},
               {"dt", sc.dt()},
               {"area", {sc.p.area.size.x, sc.p.area.size.y, sc.p.area.size.z}},
               {"base", {sc.bases[0].x, sc.bases[0].y}},
               {"radar_range", sc.p.sensor.radar_range},
               {"radio_range", sc.p.broker.radio_range}};
  return j.dump();
}

std::string format_error(const std::string& why) {
  return json{{"type", "error"}, {"message", why}}.dump(-1, ' ', false,
                                                        json::error_handler_t::replace);
}

std::string format_end(const std::string& status) {
  return json{{"type", "end"}, {"status", status}}.dump();
}

}  // namespace uavwarp::uav::feed
