// The cooperative module: the strategy that decides which target a UAV serves, talking to its
// neighbours through the Active Broker. Radio deliveries are recorded when they arrive (half a
// slice before the tick); decisions and replies happen at the tick.
#pragma once

#include "uav/common/messages.hpp"
#include "uav/modules/uav_context.hpp"

namespace uavwarp::uav {

void coop_on_radio(UavCtx& u, const RadioPayload& p);
// At the tick: settle the engaged target (u.st.engaged) and send what the protocol needs.
void coop_decide(UavCtx& u);

// ---- the strategies (one file each) ----
void self_interested_decide(UavCtx& u);
void sharing_on_radio(UavCtx& u, const RadioPayload& p);
void sharing_decide(UavCtx& u);
void team_on_radio(UavCtx& u, const RadioPayload& p);
void team_decide(UavCtx& u);
// uav.exchange_on_meeting: what a strategy makes of a neighbour's knowledge, and whom it names
// as a known target's claimant (-1: no one).
void sharing_on_exchange(UavCtx& u, const RadioPayload& p);
std::int64_t sharing_claimant(const UavCtx& u, const KnownTarget& k);
void team_on_exchange(UavCtx& u, const RadioPayload& p);
std::int64_t team_claimant(const UavCtx& u, const KnownTarget& k);
// The team strategy when the UAV leaves the mission: give back what it holds for others.
void team_leave(UavCtx& u);

// Shared by the strategies: true when the engaged target is done (emptied or lost), in which
// case the engagement is cleared and the service recorded.
bool engaged_done(UavCtx& u);
// Lost track of a known target: unseen for uav.target_timeout although it should be within
// radar range (one heard of over the radio, or left behind, may simply be far away).
bool lost_track(const UavCtx& u, const KnownTarget& k);
// Whether the UAV is within consumption range of its engaged target (then it stays on it).
bool consuming(const UavCtx& u);

}  // namespace uavwarp::uav
