#include "uav/actors/sensor.hpp"

#include <algorithm>
#include <cmath>

#include "uavwarp/context.hpp"

namespace uavwarp::uav {
namespace {

// Obstacles first (a UAV must never lose one to the contact cap), then targets, then UAVs.
int priority(ObjectKind k) {
  switch (k) {
    case ObjectKind::tower:
    case ObjectKind::aircraft:
      return 0;
    case ObjectKind::target:
      return 1;
    case ObjectKind::uav:
      return 2;
  }
  return 3;
}

bool by_kind_id(const Registration* a, const Registration* b) {
  return a->kind != b->kind ? a->kind < b->kind : a->id < b->id;
}

Contact contact_of(const Registration& r) {
  return {r.kind,
          r.id,
          static_cast<float>(r.pos.x),
          static_cast<float>(r.pos.y),
          static_cast<float>(r.pos.z),
          r.vx,
          r.vy,
          r.value,
          r.aux};
}

// The closest horizontal approach of a UAV to an obstacle over the slice that ended at the
// registrations (both assumed to fly straight at their registered velocities), or a negative
// number when they do not collide.
double collision_distance(const Registration& uav, const Registration& obs, double dt) {
  const Eigen::Vector2d pu = eig_xy(uav.pos), vu(uav.vx, uav.vy);
  const Eigen::Vector2d po = eig_xy(obs.pos), vo(obs.vx, obs.vy);
  const Eigen::Vector2d r0 = (pu - vu * dt) - (po - vo * dt);
  const Eigen::Vector2d rv = vu - vo;
  const double tau =
      rv.squaredNorm() > 1e-12 ? std::clamp(-r0.dot(rv) / rv.squaredNorm(), 0.0, dt) : dt;
  const double d = (r0 + rv * tau).norm();
  if (d >= obs.value) return -1.0;
  if (obs.kind == ObjectKind::tower) return uav.pos.z < obs.aux ? d : -1.0;
  return std::abs(uav.pos.z - obs.pos.z) < obs.aux ? d : -1.0;
}

}  // namespace

void sense(const Scenario& sc, std::span<const Registration> persistent,
           std::span<const Registration> current, double obs_time, SenseScratch& s,
           SenseOutputs& out) {
  const double radar = sc.p.sensor.radar_range;
  const double consume = sc.p.targets.consume_radius;
  s.objects.clear();
  for (const Registration& r : persistent) s.objects.push_back(&r);
  for (const Registration& r : current) s.objects.push_back(&r);
  std::sort(s.objects.begin(), s.objects.end(), by_kind_id);
  s.points.clear();
  for (const Registration* r : s.objects) s.points.push_back(xy(r->pos));
  s.index.build(s.points, radar);

  for (std::uint32_t i = 0; i < s.objects.size(); ++i) {
    const Registration& me = *s.objects[i];
    if (!(me.flags & Registration::kHome)) continue;
    if (me.kind == ObjectKind::uav) {
      s.hits.clear();
      s.index.for_each_near(s.points[i], [&](std::uint32_t j) {
        if (j == i) return;
        const Registration& o = *s.objects[j];
        const double d = dist3d(me.pos, o.pos);
        if (d <= radar) s.hits.push_back({priority(o.kind), d, j});
      });
      std::sort(s.hits.begin(), s.hits.end(),
                [&](const SenseScratch::Hit& a, const SenseScratch::Hit& b) {
                  if (a.priority != b.priority) return a.priority < b.priority;
                  if (a.distance != b.distance) return a.distance < b.distance;
                  return by_kind_id(s.objects[a.object], s.objects[b.object]);
                });
      SensorReport rep;
      rep.obs_time = obs_time;
      const std::size_t n = std::min<std::size_t>(s.hits.size(), sc.p.sensor.max_contacts);
      rep.count = static_cast<std::uint16_t>(n);
      rep.dropped = static_cast<std::uint16_t>(std::min<std::size_t>(s.hits.size() - n, 0xFFFF));
      for (std::size_t h = 0; h < n; ++h)
        rep.contacts[h] = contact_of(*s.objects[s.hits[h].object]);
      out.report(me.id, rep);
      for (const auto& h : s.hits) {
        const Registration& o = *s.objects[h.object];
        if (o.kind != ObjectKind::tower && o.kind != ObjectKind::aircraft) continue;
        const double d = collision_distance(me, o, sc.dt());
        if (d >= 0) out.collision({me.id, o.id, d});
      }
    } else if (me.kind == ObjectKind::target) {
      TargetUpdate u;
      u.obs_time = obs_time;
      s.servers.clear();
      double finder_d = 0;
      s.index.for_each_near(s.points[i], [&](std::uint32_t j) {
        const Registration& o = *s.objects[j];
        if (o.kind != ObjectKind::uav) return;
        if (dist2d(me.pos, o.pos) <= consume) s.servers.push_back(o.id);
        const double d = dist3d(me.pos, o.pos);
        if (d <= radar && (!u.detected || d < finder_d || (d == finder_d && o.id < u.finder))) {
          u.detected = 1;
          u.finder = o.id;
          finder_d = d;
        }
      });
      std::sort(s.servers.begin(), s.servers.end());
      u.in_range = static_cast<std::uint32_t>(s.servers.size());
      u.server_count = static_cast<std::uint8_t>(std::min(s.servers.size(), kMaxServers));
      std::copy(s.servers.begin(), s.servers.begin() + u.server_count, u.servers.begin());
      if (u.in_range > 0 || (u.detected && !(me.flags & Registration::kFound)))
        out.target(me.id, u);
    }
  }
}

namespace {

class CellOutputs final : public SenseOutputs {
 public:
  explicit CellOutputs(CellSender s) : s_(s) {}
  void report(std::uint32_t uav, const SensorReport& r) override {
    s_.send(s_.scenario().layout.uav(uav), r);
  }
  void target(std::uint32_t target, const TargetUpdate& u) override {
    s_.send(s_.scenario().layout.target(target), u);
  }
  void collision(const CollisionRecord& c) override { s_.context().emit(kCollisionChannel, c); }

 private:
  CellSender s_;
};

}  // namespace

bool SensorCell::take(const Event& ev, State& state) {
  if (ev.type() != kSensorRegisterMsg) return false;
  const Registration& r = ev.as<Registration>();
  if (!(r.flags & Registration::kPersistent)) {
    state.current.push_back(r);
    return true;
  }
  auto& p = state.persistent;
  auto it =
      std::lower_bound(p.begin(), p.end(), r, [](const Registration& a, const Registration& b) {
        return a.kind != b.kind ? a.kind < b.kind : a.id < b.id;
      });
  if (it != p.end() && it->kind == r.kind && it->id == r.id)
    *it = r;
  else
    p.insert(it, r);
  return true;
}

void SensorCell::flush(Context& ctx, State& state) {
  CellOutputs out(CellSender(ctx, sc_, state.sent));
  sense(sc_, state.persistent, state.current, ctx.now() - 1.5 * sc_.dt(), scratch_, out);
  state.current.clear();
}

}  // namespace uavwarp::uav
