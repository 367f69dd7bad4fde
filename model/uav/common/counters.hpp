// Per-actor counts of the messages it sent, kept in the actor's saved state so that only
// committed sends count. "Logical" counts a fan-out (one registration copy per cell) once, so
// it does not depend on the sensor/broker split; "physical" counts every kernel message.
#pragma once

#include <array>
#include <cstdint>

#include "uav/common/messages.hpp"
#include "uavwarp/context.hpp"

namespace uavwarp::uav {

struct SendCounters {
  std::array<std::uint32_t, kMsgKinds> physical{};
  std::array<std::uint32_t, kMsgKinds> logical{};
  std::array<std::uint32_t, static_cast<std::size_t>(RadioKind::kinds)> radio{};
};

template <Message M>
void counted_send(Context& ctx, SendCounters& c, ActorId dst, Time delay, const M& m,
                  bool first_copy = true) {
  ctx.send(dst, delay, m);
  ++c.physical[M::kType];
  if (first_copy) ++c.logical[M::kType];
}

}  // namespace uavwarp::uav
