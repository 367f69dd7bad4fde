// The optimistic executor: Jefferson's Time Warp on T worker threads.
//
// Each worker owns a set of LPs and one pending-event heap for all of them; it always executes its
// lowest-keyed event. An LP is the rollback unit: it keeps its processed events, the records of
// what they sent, the states it saved and the output they emitted, until GVT commits them.
// Its parts are in the folders beside this file (kernel/src/README.md); the design is in
// kernel/README.md.
#include "optimistic/cluster.hpp"

namespace uavwarp::detail {

using namespace optimistic;

RunStats run_optimistic(Setup& setup) {
  const auto t0 = std::chrono::steady_clock::now();
  Cluster cluster(setup);
  {
    std::vector<std::jthread> threads;
    for (auto& w : cluster.workers) threads.emplace_back([w = w.get()] { w->run(); });
    CommitThread(cluster.sh, cluster.sink).run_until_workers_finish();
  }
  if (cluster.sh.internal_error) throw InternalError(*cluster.sh.failure);
  cluster.sink.throw_if_failed();  // the commit thread stopped the run on it
  if (cluster.sh.failure) throw RunError(*cluster.sh.failure);
  RunStats s = cluster.stats();
  s.fingerprint = cluster.sh.fp.combine(cluster.sink.finish_model());
  finish_stats(s, setup, t0);
  return s;
}

}  // namespace uavwarp::detail
