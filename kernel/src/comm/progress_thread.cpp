#include "comm/progress_thread.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <utility>

#include "cpu_relax.hpp"
#include "spin_policy.hpp"

namespace uavwarp::detail {

ProgressThread::ProgressThread(Interconnect& inner, unsigned spin)
    : inner_(inner), spin_(std::max(1u, spin)) {
  thread_ = std::thread([this] { loop(); });
}

ProgressThread::~ProgressThread() {
  stop_.store(true, std::memory_order_release);
  thread_.join();
}

// A worker's channel, made on its first message: the thread looks only at channels that exist,
// and a worker that has never sent nor asked has nothing waiting for it that it could miss (what
// arrives for it stays in the wrapped interconnect until its channel exists).
ProgressThread::Channel& ProgressThread::channel(unsigned w) {
  if (Channel* c = w < kMaxWorkers ? channels_[w].load(std::memory_order_acquire) : nullptr)
    return *c;
  if (w >= kMaxWorkers) throw std::logic_error("ProgressThread: worker index out of range");
  std::lock_guard lock(make_mu_);
  if (Channel* c = channels_[w].load(std::memory_order_relaxed)) return *c;
  owned_.push_back(std::make_unique<Channel>());
  channels_[w].store(owned_.back().get(), std::memory_order_release);
  unsigned n = count_.load(std::memory_order_relaxed);
  while (n < w + 1 && !count_.compare_exchange_weak(n, w + 1, std::memory_order_release)) {
  }
  return *owned_.back();
}

// The worker's side: what a full ring sent back waits, in order, before anything newer.
void ProgressThread::hand_waiting(Channel& c) {
  std::size_t k = 0;
  while (k < c.out_waiting.size() && c.out.push(c.out_waiting[k])) ++k;
  if (k == 0) return;
  c.out_waiting.erase(c.out_waiting.begin(), c.out_waiting.begin() + static_cast<long>(k));
  c.out.publish();
}

void ProgressThread::send(unsigned from, unsigned rank, unsigned to,
                          std::span<const std::byte> bytes) {
  Channel& c = channel(from);
  Parcel* p = nullptr;
  if (c.out_spare.pop(&p, 1) == 0) {
    c.worker_owned.push_back(std::make_unique<Parcel>());
    p = c.worker_owned.back().get();
  }
  p->rank = rank;
  p->to = to;
  p->bytes.assign(bytes.begin(), bytes.end());
  ++c.handed;
  if (!c.out_waiting.empty()) hand_waiting(c);
  if (!c.out_waiting.empty() || !c.out.push(p)) {
    c.out_waiting.push_back(p);
    return;
  }
  c.out.publish();
}

bool ProgressThread::receive(unsigned at, std::vector<std::byte>& out) {
  Channel& c = channel(at);
  if (!c.out_waiting.empty()) hand_waiting(c);
  Parcel* p = nullptr;
  if (c.in.pop(&p, 1) == 0) return false;
  out.swap(p->bytes);  // the caller's old buffer goes back with the parcel, for the next message
  c.in_spare.push(p);  // (a full spare ring leaves the parcel unused: see pass_on)
  c.in_spare.publish();
  return true;
}

void ProgressThread::abort(int status) {
  inner_.abort(status);
  std::_Exit(status);  // (the wrapped abort does not return)
}

void ProgressThread::finish() {
  const unsigned n = count_.load(std::memory_order_acquire);
  for (unsigned w = 0; w < n; ++w) {
    Channel* c = channels_[w].load(std::memory_order_acquire);
    if (c == nullptr) continue;
    while (!c->out_waiting.empty()) {
      hand_waiting(*c);
      cpu_relax();
    }
    while (c->passed.load(std::memory_order_acquire) != c->handed) std::this_thread::yield();
  }
  inner_.finish();
}

// The thread's side of one channel: sends what the worker handed over, receives what is there.
// True when it moved anything. A parcel a full spare ring cannot take stays with its owner's list
// unused: the other side then has a ring's worth of spares and makes no new ones.
bool ProgressThread::pass_on(unsigned w, Channel& c) {
  bool moved = false;
  Parcel* batch[64];
  if (const std::size_t n = c.out.pop(batch, 64)) {
    for (std::size_t i = 0; i < n; ++i) {
      inner_.send(w, batch[i]->rank, batch[i]->to, batch[i]->bytes);
      c.out_spare.push(batch[i]);
    }
    c.out_spare.publish();
    c.passed.fetch_add(n, std::memory_order_release);
    moved = true;
  }
  std::size_t k = 0;
  while (k < c.in_waiting.size() && c.in.push(c.in_waiting[k])) ++k;
  if (k > 0) {
    c.in_waiting.erase(c.in_waiting.begin(), c.in_waiting.begin() + static_cast<long>(k));
    moved = true;
  }
  // At most a ring's worth at a time, and nothing new while older ones wait for room.
  for (std::size_t taken = 0; taken < kSlots && c.in_waiting.empty(); ++taken) {
    if (c.in_hand == nullptr && c.in_spare.pop(&c.in_hand, 1) == 0) {
      c.thread_owned.push_back(std::make_unique<Parcel>());
      c.in_hand = c.thread_owned.back().get();
    }
    if (!inner_.receive(w, c.in_hand->bytes)) break;
    if (!c.in.push(c.in_hand)) c.in_waiting.push_back(c.in_hand);
    c.in_hand = nullptr;
    moved = true;
  }
  c.in.publish();
  return moved;
}

void ProgressThread::loop() {
  unsigned idle = 0;
  while (!stop_.load(std::memory_order_acquire)) {
    bool moved = false;
    const unsigned n = count_.load(std::memory_order_acquire);
    for (unsigned w = 0; w < n; ++w)
      if (Channel* c = channels_[w].load(std::memory_order_acquire)) moved |= pass_on(w, *c);
    if (moved) {
      idle = 0;
      continue;
    }
    back_off(++idle, spin_, std::chrono::microseconds(20));  // as a waiting worker does
  }
}

}  // namespace uavwarp::detail
