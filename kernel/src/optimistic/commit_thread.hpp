// The optimistic executor's commit thread (the caller's): merges the workers' committed output in
// key order and delivers it, writes the kernel profile and the progress line, and stops the run
// when an output fails or a stop is requested.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "commit/commit_merge.hpp"
#include "commit/handoff.hpp"
#include "commit/profile_writer.hpp"
#include "executor.hpp"
#include "optimistic/shared.hpp"

namespace uavwarp::detail::optimistic {

// The commit thread (the caller's): merges the workers' committed output in key order, writes the
// profile and the progress line. It never touches an uncommitted event.
class CommitThread {
 public:
  CommitThread(Shared& sh, CommitSink& sink)
      : sh_(sh),
        sink_(sink),
        merger_(sh.slots.size()),
        profile_(sh.setup.options.profile_path, sh.setup.model.output_status()),
        latest_gvt_(sh.slots.size(), -kInf),
        progress_(sh.setup.options.progress, "optimistic", sh.setup.options.end_time) {}

  void run_until_workers_finish() {
    loop();
    progress_.finish();
  }

  // Takes every handoff and delivers what all workers have committed (everything when final).
  void collect(bool final_pass) { collect_pass(final_pass ? kInf : -kInf); }

 private:
  void loop() {
    for (;;) {
      bool all_done = true;
      for (auto& s : sh_.slots) all_done &= s.finished.load(std::memory_order_acquire);
      collect_pass(all_done ? kInf : -kInf);
      if (all_done) break;
      if (progress_.due()) {
        std::uint64_t c = 0, p = 0;
        for (auto& s : sh_.slots) {
          c += s.committed.load(std::memory_order_relaxed);
          p += s.processed.load(std::memory_order_relaxed);
        }
        progress_.maybe_print(sh_.rounds.gvt(), c, p);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  void collect_pass(double final_bound) {
    for (std::size_t w = 0; w < sh_.slots.size(); ++w) {
      auto& s = sh_.slots[w];
      // Read before taking the handoffs: everything this worker committed up to here is in them.
      latest_gvt_[w] = std::max(latest_gvt_[w], s.committed_gvt.load(std::memory_order_acquire));
      latest_round_[w] =
          std::max(latest_round_[w], s.committed_round.load(std::memory_order_acquire));
      {
        std::lock_guard lock(s.handoff_mu);
        taken_.swap(s.handoffs);
      }
      for (auto& h : taken_) {
        merger_.add(w, h.records);
        rows_.insert(rows_.end(), h.rows.begin(), h.rows.end());
      }
      {
        std::lock_guard lock(s.handoff_mu);
        for (auto& h : taken_) s.spare.push_back(std::move(h));
      }
      taken_.clear();
    }
    double bound = final_bound;
    if (bound != kInf) bound = *std::min_element(latest_gvt_.begin(), latest_gvt_.end());
    if (!sh_.failed()) merger_.deliver_below(bound, sink_);  // a failed run writes no more
    profile_.write(rows_, bound == kInf
                              ? ~std::uint64_t{0}
                              : *std::min_element(latest_round_.begin(), latest_round_.end()));
    // An output failed: stop every worker now, within this GVT round.
    if (sink_.failed() && !sh_.failed()) sh_.fail("an output failed");
    if (!sh_.failed() && stop_requested(sh_.setup.options)) sh_.fail(kStoppedMessage);
  }

  Shared& sh_;
  CommitSink& sink_;
  CommitMerger merger_;
  ProfileWriter profile_;
  std::vector<double> latest_gvt_;
  std::vector<std::uint64_t> latest_round_ = std::vector<std::uint64_t>(sh_.slots.size(), 0);
  std::vector<Handoff> taken_;
  std::vector<ProfileRow> rows_;
  Progress progress_;
};

}  // namespace uavwarp::detail::optimistic
