// The UAV actor: global control (route from the GCS, take-off and landing with the ABS), the
// trajectory planning and cooperative modules (trajectory.hpp, cooperative.hpp) and the
// physical process (kinematics.hpp), stepped once per time slice.
//
// The slice protocol: at each whole slice t an airborne UAV decides, moves, and registers its
// new position with the Sensor Simulator cells in radar range and its Active Broker cell
// (arriving at t+1). The cells flush at t+1.5: sensor reports and radio deliveries reach the
// UAV at t+2.5 and are acted on at its tick t+3.
#pragma once

#include <cstdint>

#include "uav/modules/uav_context.hpp"
#include "uav/modules/uav_state.hpp"
#include "uav/scenario/scenario.hpp"
#include "uavwarp/actor.hpp"

namespace uavwarp::uav {

class UavActor final : public Actor<UavState> {
 public:
  UavActor(const Scenario& sc, std::uint32_t index);
  void init(Context& ctx) override;
  void on_event(Context& ctx, const Event& ev) override;
  std::uint32_t index() const { return index_; }

 private:
  void on_route(UavCtx& u, const RouteReply& r);
  void on_report(UavCtx& u, const SensorReport& r);
  void on_takeoff(UavCtx& u);
  void on_landing(UavCtx& u);
  void tick(UavCtx& u);
  void register_position(UavCtx& u);
  void emit_frame(UavCtx& u);
  void emit_event(UavCtx& u, UavEventKind kind);

  const Scenario& sc_;
  std::uint32_t index_;
};

}  // namespace uavwarp::uav
