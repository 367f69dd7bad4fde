// What the results need of the actors' states, summed: a process's share of a run spread over
// processes (Model::final_share), and what the Model reads when it finishes. Every field is an
// integer sum, so the shares add up in any order to what a walk over every actor gives.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

#include "uav/common/counters.hpp"
#include "uav/common/messages.hpp"

namespace uavwarp::uav {

struct ActorTotals {
  // Which actors the totals cover: how many, and the sum of their ids (a share absorbed twice
  // or missing shows in either).
  std::uint64_t actors = 0, id_sum = 0;
  // SendCounters, summed over every actor.
  std::array<std::uint64_t, kMsgKinds> physical{}, logical{};
  std::array<std::uint64_t, static_cast<std::size_t>(RadioKind::kinds)> radio{};
  // Summed over the UAVs.
  std::uint64_t contacts_dropped = 0, knowledge_evicted = 0;
  // External vehicles: sightings and radio messages heard, over the UAVs; over the vehicles,
  // those that connected and were lost, and the states, radio messages, reports and deliveries
  // they had.
  std::uint64_t external_sightings = 0, external_heard = 0;
  std::uint64_t external_failed_at_abs = 0, external_slots_released = 0;
  std::uint64_t external_connected = 0, external_lost = 0, external_states = 0, external_radios = 0,
                external_reports = 0, external_deliveries = 0;
  // The Contract Net's counters (TeamCounters), summed over the UAVs.
  std::uint64_t calls = 0, bids = 0, awards = 0, declines = 0, reassignments = 0, decommits = 0,
                secessions = 0;

  // One actor's counters (its id, what it sent).
  void add(ActorId id, const SendCounters& sent);
  // Another share's totals.
  void add(const ActorTotals& other);
  bool operator==(const ActorTotals&) const = default;

  // The share's bytes: a tag, then the struct as it lies in memory (every process runs the same
  // build). from_bytes throws RunError for bytes to_bytes did not write.
  std::vector<std::byte> to_bytes() const;
  static ActorTotals from_bytes(std::span<const std::byte> bytes);
};
static_assert(std::is_trivially_copyable_v<ActorTotals>);

}  // namespace uavwarp::uav
