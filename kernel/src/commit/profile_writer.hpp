// The kernel profile (--profile FILE, kernel.profile): one CSV row per GVT round for every
// worker and every LP (processed, committed, rolled back, rollbacks since the previous row), in
// (round, worker, LP) order. Written by the commit thread from the workers' handoffs.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "uavwarp/output.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp::detail {

struct ProfileRow {
  std::uint64_t round;
  double wall;
  double gvt;
  std::int64_t lp;  // -1: the worker's own row
  unsigned worker;
  double lvt;
  LpStats delta;
};

class ProfileWriter {
 public:
  // resume_at: the file's size at the checkpoint a run resumes from (null: a new file).
  ProfileWriter(const std::string& path, OutputStatus& status,
                const std::uint64_t* resume_at = nullptr) {
    if (path.empty()) return;
    // (0: the run resumed from wrote none, as a lock-step or sequential one: a new file.)
    if (resume_at != nullptr && *resume_at > 0) {
      f_.reopen(path, *resume_at, status);
      return;
    }
    f_.open(path, status);
    f_.record(std::string_view(
        "round,wall_s,gvt,kind,id,worker,lvt,processed,committed,rolled_back,rollbacks\n"));
  }
  // At a checkpoint: flushed to disk; returns the file's size.
  std::uint64_t checkpoint() {
    f_.sync();
    return f_.is_open() ? f_.size() : 0;
  }

  // Writes, in (round, worker, LP) order, the rows of rounds up to `upto`; keeps the rest for
  // later, since a worker's rows for a round may arrive a pass after another worker's.
  void write(std::vector<ProfileRow>& rows, std::uint64_t upto) {
    if (!f_.is_open()) {
      rows.clear();
      return;
    }
    std::sort(rows.begin(), rows.end(), [](const ProfileRow& a, const ProfileRow& b) {
      if (a.round != b.round) return a.round < b.round;
      if (a.worker != b.worker) return a.worker < b.worker;
      return a.lp < b.lp;
    });
    const auto stop =
        std::find_if(rows.begin(), rows.end(), [&](const ProfileRow& r) { return r.round > upto; });
    for (auto it = rows.begin(); it != stop; ++it) {
      const ProfileRow& r = *it;
      f_.printf("%llu,%.6f,%.17g,%s,%lld,%u,%.17g,%llu,%llu,%llu,%llu\n",
                static_cast<unsigned long long>(r.round), r.wall, r.gvt, r.lp < 0 ? "worker" : "lp",
                static_cast<long long>(r.lp < 0 ? r.worker : r.lp), r.worker, r.lvt,
                static_cast<unsigned long long>(r.delta.processed),
                static_cast<unsigned long long>(r.delta.committed),
                static_cast<unsigned long long>(r.delta.rolled_back),
                static_cast<unsigned long long>(r.delta.rollbacks));
    }
    rows.erase(rows.begin(), stop);
  }

 private:
  OutputStream f_;
};

}  // namespace uavwarp::detail
