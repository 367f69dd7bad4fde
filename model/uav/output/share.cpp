#include "uav/output/share.hpp"

#include <cstring>
#include <string>

#include "uavwarp/run.hpp"

namespace uavwarp::uav {
namespace {

// "UAVSHR" and a version: a share from another model or another layout of this one is refused.
constexpr std::uint64_t kTag = 0x0001'5248'5356'4155ull;

}  // namespace

void ActorTotals::add(ActorId id, const SendCounters& sent) {
  ++actors;
  id_sum += id;
  for (std::size_t i = 0; i < sent.physical.size(); ++i) {
    physical[i] += sent.physical[i];
    logical[i] += sent.logical[i];
  }
  for (std::size_t i = 0; i < sent.radio.size(); ++i) radio[i] += sent.radio[i];
}

void ActorTotals::add(const ActorTotals& o) {
  actors += o.actors;
  id_sum += o.id_sum;
  for (std::size_t i = 0; i < physical.size(); ++i) {
    physical[i] += o.physical[i];
    logical[i] += o.logical[i];
  }
  for (std::size_t i = 0; i < radio.size(); ++i) radio[i] += o.radio[i];
  contacts_dropped += o.contacts_dropped;
  knowledge_evicted += o.knowledge_evicted;
  external_sightings += o.external_sightings;
  external_heard += o.external_heard;
  external_failed_at_abs += o.external_failed_at_abs;
  external_slots_released += o.external_slots_released;
  external_connected += o.external_connected;
  external_lost += o.external_lost;
  external_states += o.external_states;
  external_radios += o.external_radios;
  external_reports += o.external_reports;
  external_deliveries += o.external_deliveries;
  calls += o.calls;
  bids += o.bids;
  awards += o.awards;
  declines += o.declines;
  reassignments += o.reassignments;
  decommits += o.decommits;
  secessions += o.secessions;
}

std::vector<std::byte> ActorTotals::to_bytes() const {
  std::vector<std::byte> out(sizeof kTag + sizeof(ActorTotals));
  std::memcpy(out.data(), &kTag, sizeof kTag);
  std::memcpy(out.data() + sizeof kTag, this, sizeof(ActorTotals));
  return out;
}

ActorTotals ActorTotals::from_bytes(std::span<const std::byte> bytes) {
  std::uint64_t tag = 0;
  if (bytes.size() == sizeof kTag + sizeof(ActorTotals))
    std::memcpy(&tag, bytes.data(), sizeof kTag);
  if (tag != kTag)
    throw RunError("uav: a final share of " + std::to_string(bytes.size()) +
                   " bytes that this model did not write (expected " +
                   std::to_string(sizeof kTag + sizeof(ActorTotals)) + " bytes, tagged)");
  ActorTotals t;
  std::memcpy(&t, bytes.data() + sizeof kTag, sizeof(ActorTotals));
  return t;
}

}  // namespace uavwarp::uav
