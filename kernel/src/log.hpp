// An append-at-the-back, drop-at-the-front sequence with stable logical indices: the shape of
// every Time Warp history (processed events, sent records, saved states, tentative output).
// Rollback truncates the back, fossil collection drops the front; storage is compacted in place
// and never handed back, so steady state allocates nothing.
#pragma once

#include <cassert>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>

namespace uavwarp::detail {

// Storage is its own, not a std::vector: every event appends a few records and a state snapshot,
// and a vector's resize() for those bytes is an out-of-line call that zero-fills what the
// snapshot overwrites at once (about 60 instructions of a PHOLD event's ~1,200).
template <class T>
class Log {
  static_assert(std::is_trivially_copyable_v<T>, "moved with memcpy/realloc");

 public:
  using Index = std::uint64_t;

  Log() = default;
  Log(const Log&) = delete;
  Log& operator=(const Log&) = delete;

  Index begin() const noexcept { return head_; }
  Index end() const noexcept { return base_ + size_; }
  bool empty() const noexcept { return begin() == end(); }
  std::size_t size() const noexcept { return static_cast<std::size_t>(end() - begin()); }

  T& operator[](Index i) noexcept {
    assert(i >= head_ && i < end());
    return data_.get()[static_cast<std::size_t>(i - base_)];
  }
  const T& operator[](Index i) const noexcept {
    assert(i >= head_ && i < end());
    return data_.get()[static_cast<std::size_t>(i - base_)];
  }
  T& back() noexcept { return data_.get()[size_ - 1]; }
  T* at_ptr(Index i) noexcept { return data_.get() + static_cast<std::size_t>(i - base_); }

  void push_back(const T& v) {
    if (size_ == cap_) [[unlikely]]
      grow(1);
    data_.get()[size_++] = v;
  }
  // Appends n elements left for the caller to write, and returns where they start.
  T* append(std::size_t n) {
    if (cap_ - size_ < n) [[unlikely]]
      grow(n);
    T* p = data_.get() + size_;
    size_ += n;
    return p;
  }

  void truncate(Index new_end) noexcept {
    assert(new_end >= head_ && new_end <= end());
    size_ = static_cast<std::size_t>(new_end - base_);
  }

  void drop_front(Index new_begin) noexcept {
    assert(new_begin >= head_ && new_begin <= end());
    head_ = new_begin;
    const std::size_t dead = static_cast<std::size_t>(head_ - base_);
    // Compact once the dead prefix outweighs the live part: amortised O(1) per element, and the
    // storage stays within about twice what is live plus a page.
    if (dead >= kMinCompact && dead * 2 >= size_) {
      std::memmove(data_.get(), data_.get() + dead, (size_ - dead) * sizeof(T));
      size_ -= dead;
      base_ = head_;
    }
  }

  std::size_t live_bytes() const noexcept { return size() * sizeof(T); }

 private:
  // A page's worth: an LP's logs hold a GVT round or so of entries each, and a fixed 1024 entries
  // would keep several times that (3-7 MB over PHOLD's 32-64 LPs) resident for nothing.
  static constexpr std::size_t kMinCompact = 4096 / sizeof(T) > 16 ? 4096 / sizeof(T) : 16;

  void grow(std::size_t n) {
    std::size_t cap = cap_ == 0 ? kMinCompact : cap_ * 2;
    while (cap - size_ < n) cap *= 2;
    void* p = std::realloc(data_.get(), cap * sizeof(T));
    if (p == nullptr) throw std::bad_alloc();
    data_.release();
    data_.reset(static_cast<T*>(p));
    cap_ = cap;
  }

  struct Free {
    void operator()(T* p) const noexcept { std::free(p); }
  };
  std::unique_ptr<T, Free> data_;
  std::size_t size_ = 0;
  std::size_t cap_ = 0;
  Index base_ = 0;  // logical index of data_[0]
  Index head_ = 0;  // first live element
};

}  // namespace uavwarp::detail
