// The feed's wire format (docs/feed.md): newline-delimited JSON, version 1. Parsing a vehicle's
// line into the input it becomes, and writing what the simulation hands a vehicle. Pure
// functions: the server (feed_server.hpp) and the replay (feed_replay.hpp) share them, so a
// replayed line becomes the same bytes it became live.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <variant>

#include <nlohmann/json.hpp>

#include "uav/common/messages.hpp"
#include "uav/output/records.hpp"
#include "uav/scenario/scenario.hpp"

namespace uavwarp::uav::feed {

inline constexpr int kVersion = 1;
inline constexpr std::size_t kMaxLine = 64 * 1024;  // longer: the vehicle is cut off

struct Hello {
  std::string id, kind;
};
struct Bye {};
// A vehicle message, checked: one of these, or an error saying why it was dropped.
using Inbound = std::variant<Hello, FeedState, FeedRadio, FeedRequest, Bye>;
struct Rejected {
  std::string why;
};

// Parses one line from a vehicle. `last_time`: the time of its latest accepted state (a state
// must not go back in time); `hello_seen`: whether it has said hello (it must, first, once).
std::variant<Inbound, Rejected> parse_line(std::string_view line, const Scenario& sc,
                                           bool hello_seen, double last_time);
// The same for an already parsed object (the replay's "msg").
std::variant<Inbound, Rejected> parse_message(const nlohmann::json& j, const Scenario& sc,
                                              bool hello_seen, double last_time);

// One line to a vehicle (no newline): what a committed kFeedChannel record says, at `time`.
std::string format_record(double time, const FeedOutHeader& h, std::span<const std::byte> body);
// The server's own lines: the slot it gave, an error, the end of the run.
std::string format_welcome(const Scenario& sc, std::uint32_t vehicle);
std::string format_error(const std::string& why);
std::string format_end(const std::string& status);

}  // namespace uavwarp::uav::feed
