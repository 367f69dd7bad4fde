// The Interconnect over MPI (uavwarp/interconnect.hpp says who calls what).
//
// Each kind of traffic has its own communicator, so that a probe for one never matches another:
// events (tag = the receiving worker, so that each worker probes only for its own, from any
// process), committed output to rank 0, the GVT reductions (and the collectives between a
// checkpointed run's segments), and an interrupted run's cut. Sends are MPI_Isend from a buffer
// the lane keeps until the request completes; completed buffers are reused, so once warm a send
// allocates nothing. Receives are MPI_Improbe then MPI_Mrecv: the size is known before the
// buffer is sized, and a matched message cannot be taken by another thread's probe.
#include <mpi.h>

#include <algorithm>
#include <cstdlib>
#include <deque>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "uavwarp/mpi.hpp"

namespace uavwarp::mpi {

namespace {

// One thread's sends in flight, oldest first, and the buffers of completed ones.
class Lane {
 public:
  void send(const void* data, std::size_t n, int rank, int tag, MPI_Comm comm) {
    reap();
    std::vector<std::byte> buf;
    if (!spare_.empty()) {
      buf = std::move(spare_.back());
      spare_.pop_back();
    }
    buf.assign(static_cast<const std::byte*>(data), static_cast<const std::byte*>(data) + n);
    inflight_.push_back({MPI_REQUEST_NULL, std::move(buf)});
    Outgoing& o = inflight_.back();
    MPI_Isend(o.bytes.data(), static_cast<int>(o.bytes.size()), MPI_BYTE, rank, tag, comm, &o.req);
  }
  void wait_all() {
    for (Outgoing& o : inflight_) MPI_Wait(&o.req, MPI_STATUS_IGNORE);
    inflight_.clear();
  }

 private:
  void reap() {
    while (!inflight_.empty()) {
      int done = 0;
      MPI_Test(&inflight_.front().req, &done, MPI_STATUS_IGNORE);
      if (!done) return;
      spare_.push_back(std::move(inflight_.front().bytes));
      inflight_.pop_front();
    }
  }
  struct Outgoing {
    MPI_Request req;
    std::vector<std::byte> bytes;
  };
  std::deque<Outgoing> inflight_;
  std::vector<std::vector<std::byte>> spare_;
};

bool receive_from(MPI_Comm comm, int tag, std::vector<std::byte>& out, int* source) {
  int flag = 0;
  MPI_Message msg;
  MPI_Status st;
  MPI_Improbe(MPI_ANY_SOURCE, tag, comm, &flag, &msg, &st);
  if (!flag) return false;
  int n = 0;
  MPI_Get_count(&st, MPI_BYTE, &n);
  out.resize(static_cast<std::size_t>(n));
  MPI_Mrecv(out.data(), n, MPI_BYTE, &msg, MPI_STATUS_IGNORE);
  if (source != nullptr) *source = st.MPI_SOURCE;
  return true;
}

class MpiInterconnect final : public Interconnect {
 public:
  MpiInterconnect() {
    int r = 0, n = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &r);
    MPI_Comm_size(MPI_COMM_WORLD, &n);
    rank_ = static_cast<unsigned>(r);
    size_ = static_cast<unsigned>(n);
    MPI_Comm_dup(MPI_COMM_WORLD, &events_);
    MPI_Comm_dup(MPI_COMM_WORLD, &output_);
    MPI_Comm_dup(MPI_COMM_WORLD, &gvt_);
    MPI_Comm_dup(MPI_COMM_WORLD, &control_);
  }
  ~MpiInterconnect() override {
    finish();
    MPI_Comm_free(&control_);
    MPI_Comm_free(&gvt_);
    MPI_Comm_free(&output_);
    MPI_Comm_free(&events_);
  }

  unsigned rank() const override { return rank_; }
  unsigned size() const override { return size_; }

  void send(unsigned from, unsigned rank, unsigned to, std::span<const std::byte> bytes) override {
    lane(from).send(bytes.data(), bytes.size(), static_cast<int>(rank), static_cast<int>(to),
                    events_);
  }
  bool receive(unsigned at, std::vector<std::byte>& out) override {
    return receive_from(events_, static_cast<int>(at), out, nullptr);
  }

  void start_reduction(const Reduction& mine) override {
    in_ = mine;
    MPI_Iallreduce(in_.sums, out_.sums, 3, MPI_UINT64_T, MPI_SUM, gvt_, &reqs_[0]);
    MPI_Iallreduce(in_.mins, out_.mins, 2, MPI_DOUBLE, MPI_MIN, gvt_, &reqs_[1]);
  }
  bool test_reduction(Reduction& out) override {
    int done = 0;
    MPI_Testall(2, reqs_, &done, MPI_STATUSES_IGNORE);
    if (done) out = out_;
    return done != 0;
  }

  void to_root(std::span<const std::byte> bytes) override {
    root_lane_.send(bytes.data(), bytes.size(), 0, 0, output_);
  }
  bool at_root(unsigned& from, std::vector<std::byte>& out) override {
    int src = 0;
    if (!receive_from(output_, 0, out, &src)) return false;
    from = static_cast<unsigned>(src);
    return true;
  }

  std::vector<std::vector<std::byte>> gather(std::span<const std::byte> mine) override {
    const int n = static_cast<int>(mine.size());
    std::vector<int> counts(rank_ == 0 ? size_ : 0), offsets;
    MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, gvt_);
    std::vector<std::byte> all;
    if (rank_ == 0) {
      int total = 0;
      for (int c : counts) {
        offsets.push_back(total);
        total += c;
      }
      all.resize(static_cast<std::size_t>(total));
    }
    MPI_Gatherv(mine.data(), n, MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE, 0,
                gvt_);
    std::vector<std::vector<std::byte>> out;
    for (std::size_t r = 0; r < counts.size(); ++r)
      out.emplace_back(all.begin() + offsets[r], all.begin() + offsets[r] + counts[r]);
    return out;
  }
  bool agree(std::uint64_t value) override {
    std::uint64_t v[2] = {value, ~value}, m[2] = {0, 0};
    MPI_Allreduce(v, m, 2, MPI_UINT64_T, MPI_MAX, gvt_);
    return m[0] == value && m[1] == ~value;  // the largest and the smallest are this one
  }
  void broadcast(std::vector<std::byte>& bytes) override {
    std::uint64_t n = bytes.size();
    MPI_Bcast(&n, 1, MPI_UINT64_T, 0, gvt_);
    bytes.resize(n);
    // MPI counts are ints: a large checkpoint goes in pieces.
    constexpr std::uint64_t kPiece = std::uint64_t{1} << 30;
    for (std::uint64_t at = 0; at < n; at += kPiece)
      MPI_Bcast(bytes.data() + at, static_cast<int>(std::min(kPiece, n - at)), MPI_BYTE, 0, gvt_);
  }
  double all_max(double value) override {
    double m = value;
    MPI_Allreduce(&value, &m, 1, MPI_DOUBLE, MPI_MAX, control_);
    return m;
  }
  void finish() override {
    for (auto& l : lanes_)
      if (l) l->wait_all();
    root_lane_.wait_all();
  }
  [[noreturn]] void abort(int status) override {
    MPI_Abort(MPI_COMM_WORLD, status);
    std::_Exit(status);  // MPI_Abort does not return; this keeps the promise if it did
  }

 private:
  // Each worker's own lane, made by its thread on its first send: no other thread touches it.
  Lane& lane(unsigned w) {
    if (w >= lanes_.size()) throw std::logic_error("MpiInterconnect: worker index out of range");
    if (!lanes_[w]) lanes_[w] = std::make_unique<Lane>();
    return *lanes_[w];
  }

  unsigned rank_ = 0, size_ = 1;
  MPI_Comm events_, output_, gvt_, control_;
  std::vector<std::unique_ptr<Lane>> lanes_ = std::vector<std::unique_ptr<Lane>>(1024);
  Lane root_lane_;
  Reduction in_, out_;
  MPI_Request reqs_[2] = {MPI_REQUEST_NULL, MPI_REQUEST_NULL};
};

}  // namespace

Session::Session(int& argc, char**& argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_ARE_FATAL);
  if (provided < MPI_THREAD_MULTIPLE) {
    MPI_Finalize();
    throw std::runtime_error(
        "the MPI library does not support MPI_THREAD_MULTIPLE, which a run across processes "
        "needs (each worker thread sends and receives its own events)");
  }
  ic_ = std::make_unique<MpiInterconnect>();
}

Session::~Session() {
  ic_.reset();
  MPI_Finalize();
}

}  // namespace uavwarp::mpi
