// The optimistic executor's commit thread (the caller's): merges the workers' committed output in
// key order and delivers it, writes the kernel profile and the progress line, and stops the run
// when an output fails or a stop is requested.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "commit/commit_merge.hpp"
#include "commit/handoff.hpp"
#include "commit/profile_writer.hpp"
#include "executor.hpp"
#include "optimistic/shared.hpp"
#include "uavwarp/interconnect.hpp"

namespace uavwarp::detail::optimistic {

// The commit thread (the caller's): merges the workers' committed output in key order, writes the
// profile and the progress line. It never touches an uncommitted event.
class CommitThread {
 public:
  CommitThread(Shared& sh, CommitSink& sink)
      : sh_(sh),
        sink_(sink),
        ic_(sh.setup.ranks > 1 ? sh.setup.ic : nullptr),
        root_(ic_ == nullptr || sh.setup.rank == 0),
        locals_(sh.slots.size()),
        // Rank 0 merges its workers' output and every other process's, as one source each.
        sources_(locals_ + (ic_ != nullptr && root_ ? sh.setup.ranks - 1 : 0)),
        merger_(sources_),
        own_profile_(
            root_ && sh.setup.profile == nullptr ? sh.setup.options.profile_path : std::string(),
            sh.setup.model.output_status()),
        profile_(sh.setup.profile != nullptr ? *sh.setup.profile : own_profile_),
        latest_gvt_(sources_, -kInf),
        latest_round_(sources_, 0),
        remote_final_(sources_ - locals_, false),
        remote_counts_(sources_ - locals_),
        progress_(sh.setup.options.progress && root_, "optimistic", sh.setup.run_end,
                  sh.setup.pacer, root_ ? &sh.setup.options.on_live : nullptr) {
    if (sh.setup.options.on_live) {
      lp_rollbacks_.assign(sh.setup.lps, 0);
      progress_.set_lp_rollbacks(&lp_rollbacks_);
    }
  }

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
      // Rank 0 is done when every other process has sent its last output too.
      const bool remote_done =
          std::find(remote_final_.begin(), remote_final_.end(), false) == remote_final_.end();
      collect_pass(all_done ? kInf : -kInf);
      // Interrupted across processes, the run (or its segment) ends at a cut, once every process
      // knows of it (RankRounds::interrupt_agreed): the latest time any worker of any process
      // ran at. Each process takes part, even one whose workers finished meanwhile: the others
      // wait for it in the cut's collective.
      const bool cut_owed = ic_ != nullptr && !sh_.failed() && sh_.rank_rounds.interrupt_agreed() &&
                            !sh_.cut_published.load(std::memory_order_relaxed);
      if (cut_owed) arrange_cut();
      if (all_done && !cut_owed && (remote_done || sh_.failed())) break;
      if (ic_ != nullptr) watch();
      if (progress_.due()) {
        std::uint64_t c = 0, p = 0;
        for (auto& s : sh_.slots) {
          c += s.committed.load(std::memory_order_relaxed);
          p += s.processed.load(std::memory_order_relaxed);
        }
        for (const auto& rc : remote_counts_) {
          c += rc.committed;
          p += rc.processed;
        }
        progress_.maybe_print(sh_.rounds.gvt(), c, p);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  // Across processes: no completed round and no shipment for watchdog_seconds means another
  // process has stopped answering (stopped, or its host lost): stop this one, which then ends
  // the job (the CLI's abort), rather than wait forever.
  void watch() {
    const double limit = sh_.setup.options.watchdog_seconds;
    if (limit <= 0) return;
    const auto now = std::chrono::steady_clock::now();
    const std::uint64_t progress = sh_.rounds.done() + shipments_;
    if (progress != watched_progress_) {
      watched_progress_ = progress;
      watched_since_ = now;
      return;
    }
    if (std::chrono::duration<double>(now - watched_since_).count() < limit || sh_.failed()) return;
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "no GVT progress for %.0f s (GVT %.17g): another process of the run has stopped "
                  "answering (kernel.watchdog_seconds)",
                  limit, sh_.rounds.gvt());
    sh_.fail(buf);
  }

  // What a process ships to rank 0 after each pass: how far its output is complete, its
  // profile rows, then its committed records in key order (RecordHeader + bytes each).
  struct Shipment {
    double bound;
    std::uint64_t round;
    std::uint64_t committed, processed;  // for rank 0's progress line
    std::uint32_t final_pass;
    std::uint32_t rows;
  };

  void ship(double bound, bool final_pass) {
    shipped_records_.clear();
    merger_.take_below(bound, shipped_records_);
    const std::uint64_t round = final_pass
                                    ? ~std::uint64_t{0}
                                    : *std::min_element(latest_round_.begin(), latest_round_.end());
    if (!final_pass && shipped_records_.order.empty() && rows_.empty() && bound == shipped_bound_)
      return;
    shipped_bound_ = bound;
    Shipment h{bound, round, 0, 0, final_pass ? 1u : 0u, static_cast<std::uint32_t>(rows_.size())};
    for (auto& s : sh_.slots) {
      h.committed += s.committed.load(std::memory_order_relaxed);
      h.processed += s.processed.load(std::memory_order_relaxed);
    }
    message_.resize(sizeof h + rows_.size() * sizeof(ProfileRow));
    std::memcpy(message_.data(), &h, sizeof h);
    if (!rows_.empty())
      std::memcpy(message_.data() + sizeof h, rows_.data(), rows_.size() * sizeof(ProfileRow));
    rows_.clear();
    message_.insert(message_.end(), shipped_records_.data.begin(), shipped_records_.data.end());
    ic_->to_root(message_);
  }

  // Rank 0: takes in what the other processes shipped.
  void take_shipments() {
    unsigned from = 0;
    while (ic_->at_root(from, message_)) {
      Shipment h;
      std::memcpy(&h, message_.data(), sizeof h);
      const std::size_t source = locals_ + from - 1;
      const std::size_t rows_at = sizeof h, records_at = rows_at + h.rows * sizeof(ProfileRow);
      for (std::uint32_t i = 0; i < h.rows; ++i) {
        ProfileRow r;
        std::memcpy(&r, message_.data() + rows_at + i * sizeof(ProfileRow), sizeof r);
        rows_.push_back(r);
      }
      merger_.add_packed(source, std::span<const std::byte>(message_).subspan(records_at));
      latest_gvt_[source] = std::max(latest_gvt_[source], h.bound);
      latest_round_[source] = std::max(latest_round_[source], h.round);
      remote_counts_[source - locals_] = {h.committed, h.processed};
      if (h.final_pass) remote_final_[source - locals_] = true;
      ++shipments_;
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
        if (!lp_rollbacks_.empty())
          for (const ProfileRow& r : h.rows)
            if (r.lp >= 0 && static_cast<std::size_t>(r.lp) < lp_rollbacks_.size())
              lp_rollbacks_[static_cast<std::size_t>(r.lp)] += r.delta.rollbacks;
      }
      {
        std::lock_guard lock(s.handoff_mu);
        for (auto& h : taken_) s.spare.push_back(std::move(h));
      }
      taken_.clear();
    }
    if (ic_ != nullptr && root_) take_shipments();
    double bound = final_bound;
    if (bound != kInf) bound = *std::min_element(latest_gvt_.begin(), latest_gvt_.end());
    // Rank 0's last pass waits for every other process's last shipment.
    if (bound == kInf && !remote_final_.empty())
      for (std::size_t s = locals_; s < sources_; ++s)
        if (!remote_final_[s - locals_]) bound = std::min(bound, latest_gvt_[s]);
    if (!root_) {  // the output goes to rank 0, which delivers it
      if (!sh_.failed()) ship(bound, final_bound == kInf);
      return;
    }
    if (!sh_.failed()) merger_.deliver_below(bound, sink_);  // a failed run writes no more
    if (Pacer* pacer = sh_.setup.pacer; pacer != nullptr && std::isfinite(bound))
      pacer->observe(bound);
    profile_.write(rows_, bound == kInf
                              ? ~std::uint64_t{0}
                              : *std::min_element(latest_round_.begin(), latest_round_.end()));
    // An output failed: stop every worker now, within this GVT round.
    if (sink_.failed() && !sh_.failed()) sh_.fail("an output failed");
    if (!sh_.failed() && stop_requested(sh_.setup.options)) sh_.fail(kStoppedMessage);
    // Interrupted: everything below the bound is delivered; stop the workers, deliver no more.
    // A run in segments ends its segment early at a clean cut instead (Shared::cut_requested),
    // as does a run across processes (loop(): its processes agree on the cut).
    if (!sh_.failed() && ic_ == nullptr && interrupt_requested(sh_.setup.options)) {
      if (sh_.setup.out != nullptr) {
        arrange_cut();
      } else if (bound < sh_.setup.options.end_time) {
        sh_.interrupted_at = std::max(bound, 0.0);
        sh_.stop.store(true, std::memory_order_release);
      }
    }
  }

  // Once every worker has paused (or finished), the segment's end just above the latest time any
  // of them ran an event at: nothing at or above it has run, everything below it will.
  void arrange_cut() {
    if (sh_.cut_published.load(std::memory_order_relaxed)) return;
    sh_.cut_requested.store(true, std::memory_order_relaxed);
    double high = -kInf;
    for (auto& s : sh_.slots) {
      if (!s.paused.load(std::memory_order_acquire) && !s.finished.load(std::memory_order_acquire))
        return;
      high = std::max(high, s.high_water.load(std::memory_order_relaxed));
    }
    if (ic_ != nullptr) high = ic_->all_max(high);  // every process is here, its workers paused
    Time end = sh_.setup.options.end_time;
    if (high > -kInf) end = std::min(end, std::nextafter(high, kInf));
    sh_.rank_rounds.lower_end(end);
    sh_.cut_end.store(end, std::memory_order_relaxed);
    sh_.cut_published.store(true, std::memory_order_release);
  }

  Shared& sh_;
  CommitSink& sink_;
  Interconnect* ic_;  // null in a run of one process
  bool root_;         // delivers the output (rank 0, or the only process)
  std::size_t locals_, sources_;
  CommitMerger merger_;
  ProfileWriter own_profile_;  // a whole run's; a run in segments shares one (Setup::profile)
  ProfileWriter& profile_;
  std::vector<double> latest_gvt_;
  std::vector<std::uint64_t> latest_round_;
  std::vector<bool> remote_final_;  // rank 0: by source past the local workers
  struct Counts {
    std::uint64_t committed = 0, processed = 0;
  };
  std::vector<Counts> remote_counts_;
  std::vector<Handoff> taken_;
  std::vector<ProfileRow> rows_;
  RecordBatch shipped_records_;
  std::vector<std::byte> message_;
  double shipped_bound_ = -kInf;
  std::uint64_t shipments_ = 0, watched_progress_ = ~std::uint64_t{0};
  std::chrono::steady_clock::time_point watched_since_;
  Progress progress_;
  std::vector<std::uint64_t> lp_rollbacks_;  // for the live view, from the profile rows
};

}  // namespace uavwarp::detail::optimistic
