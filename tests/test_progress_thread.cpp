// The progress thread (comm/progress_thread.hpp) over an interconnect that loops every event back
// to this process: everything sent arrives, in order per sender, intact, and only the progress
// thread calls the wrapped send() and receive(). The runs across processes that use it are in
// tests/mpi (mpi.phold.progress_thread*, mpi.small.team.progress_thread); this one also runs
// under ThreadSanitizer, which the MPI tests cannot.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

#include "comm/progress_thread.hpp"

namespace {

using uavwarp::Interconnect;
using uavwarp::detail::ProgressThread;

// Two processes' worth of interconnect in one: an event sent to worker `to` of any process comes
// back to local worker `to`. Notes which threads call send() and receive().
class Loopback final : public Interconnect {
 public:
  explicit Loopback(unsigned workers) : queues_(workers) {}
  unsigned rank() const override { return 0; }
  unsigned size() const override { return 2; }
  void send(unsigned, unsigned, unsigned to, std::span<const std::byte> bytes) override {
    note_caller();
    std::lock_guard lock(mu_);
    queues_[to].emplace_back(bytes.begin(), bytes.end());
    ++sent_;
  }
  bool receive(unsigned at, std::vector<std::byte>& out) override {
    note_caller();
    std::lock_guard lock(mu_);
    if (queues_[at].empty()) return false;
    out = std::move(queues_[at].front());
    queues_[at].pop_front();
    return true;
  }
  void start_reduction(const Reduction&) override {}
  bool test_reduction(Reduction&) override { return true; }
  void to_root(std::span<const std::byte>) override {}
  bool at_root(unsigned&, std::vector<std::byte>&) override { return false; }
  std::vector<std::vector<std::byte>> gather(std::span<const std::byte>) override { return {}; }
  bool agree(std::uint64_t) override { return true; }
  void broadcast(std::vector<std::byte>&) override {}
  double all_max(double v) override { return v; }
  void finish() override { finished_ = true; }
  [[noreturn]] void abort(int status) override { std::_Exit(status); }

  std::uint64_t sent() {
    std::lock_guard lock(mu_);
    return sent_;
  }
  bool finished() const { return finished_; }
  // Whether every send() and receive() came from one thread, and that was not `other`.
  bool one_caller_other_than(std::thread::id other) {
    std::lock_guard lock(mu_);
    return !several_callers_ && caller_ != other;
  }

 private:
  void note_caller() {
    std::lock_guard lock(mu_);
    if (caller_ == std::thread::id{}) caller_ = std::this_thread::get_id();
    several_callers_ |= caller_ != std::this_thread::get_id();
  }
  std::mutex mu_;
  std::vector<std::deque<std::vector<std::byte>>> queues_;
  std::uint64_t sent_ = 0;
  std::thread::id caller_;
  bool several_callers_ = false;
  bool finished_ = false;
};

// A message: sender, sequence number, then `len` bytes derived from both (lengths vary, so that
// reused buffers are resized both ways).
std::vector<std::byte> message(std::uint32_t from, std::uint32_t seq) {
  const std::size_t len = (seq * 37 + from * 11) % 200;
  std::vector<std::byte> m(8 + len);
  std::memcpy(m.data(), &from, 4);
  std::memcpy(m.data() + 4, &seq, 4);
  for (std::size_t i = 0; i < len; ++i) m[8 + i] = static_cast<std::byte>(seq + i * from);
  return m;
}

// Checks that `m` is message(from, expected next from that sender); false (with a gtest failure)
// otherwise.
bool check(const std::vector<std::byte>& m, std::vector<std::uint32_t>& next) {
  if (m.size() < 8) {
    ADD_FAILURE() << "a message of " << m.size() << " bytes";
    return false;
  }
  std::uint32_t from = 0, seq = 0;
  std::memcpy(&from, m.data(), 4);
  std::memcpy(&seq, m.data() + 4, 4);
  if (from >= next.size() || seq != next[from] || m != message(from, seq)) {
    ADD_FAILURE() << "from " << from << " seq " << seq << ", expected seq "
                  << (from < next.size() ? next[from] : 0);
    return false;
  }
  ++next[from];
  return true;
}

TEST(ProgressThread, EveryEventArrivesInOrderPerSenderFromWorkersSendingAtOnce) {
  constexpr unsigned kWorkers = 3;
  constexpr std::uint32_t kPerPair = 20000;
  Loopback inner(kWorkers);
  {
    ProgressThread pt(inner, 64);
    std::atomic<bool> ok{true};
    std::vector<std::thread> workers;
    for (unsigned w = 0; w < kWorkers; ++w) {
      workers.emplace_back([&, w] {
        std::vector<std::uint32_t> next(kWorkers, 0);
        std::vector<std::uint32_t> seq(kWorkers, 0);
        std::uint64_t got = 0;
        std::vector<std::byte> in;
        // Sends and receives interleaved, as a worker does.
        while (got < std::uint64_t{kWorkers} * kPerPair) {
          for (unsigned to = 0; to < kWorkers; ++to)
            if (seq[to] < kPerPair) {
              // The sequence counts per (sender, receiver) pair, which is what the receiver sees.
              pt.send(w, 1, to, message(w, seq[to]++));
            }
          while (pt.receive(w, in)) {
            if (!check(in, next)) {
              ok = false;
              return;
            }
            ++got;
          }
        }
      });
    }
    for (auto& t : workers) t.join();
    EXPECT_TRUE(ok);
    pt.finish();
    EXPECT_EQ(inner.sent(), std::uint64_t{kWorkers} * kWorkers * kPerPair);
    EXPECT_TRUE(inner.finished());
  }
  EXPECT_TRUE(inner.one_caller_other_than(std::this_thread::get_id()));
}

// More than a ring holds, sent before anything is received: what a full ring cannot take waits,
// on both sides, and still comes out in order; finish() returns only once all has been passed on.
TEST(ProgressThread, ABurstLargerThanTheRingsWaitsAndKeepsItsOrder) {
  constexpr std::uint32_t kBurst = 5000;
  Loopback inner(1);
  ProgressThread pt(inner, 64);
  for (std::uint32_t s = 0; s < kBurst; ++s) pt.send(0, 1, 0, message(0, s));
  pt.finish();
  EXPECT_EQ(inner.sent(), kBurst);
  std::vector<std::uint32_t> next(1, 0);
  std::vector<std::byte> in;
  // The thread may still be moving received ones into the ring: wait for the whole burst.
  for (std::uint32_t got = 0; got < kBurst;) {
    if (!pt.receive(0, in)) {
      std::this_thread::yield();
      continue;
    }
    ASSERT_TRUE(check(in, next));
    ++got;
  }
  EXPECT_FALSE(pt.receive(0, in));
}

}  // namespace
