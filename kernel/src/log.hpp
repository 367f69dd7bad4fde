// An append-at-the-back, drop-at-the-front sequence with stable logical indices: the shape of
// every Time Warp history (processed events, sent records, saved states, tentative output).
// Rollback truncates the back, fossil collection drops the front; storage is compacted in place
// and never handed back, so steady state allocates nothing.
#pragma once

#include <cassert>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace uavwarp::detail {

template <class T>
class Log {
 public:
  using Index = std::uint64_t;

  Index begin() const noexcept { return head_; }
  Index end() const noexcept { return base_ + data_.size(); }
  bool empty() const noexcept { return begin() == end(); }
  std::size_t size() const noexcept { return static_cast<std::size_t>(end() - begin()); }

  T& operator[](Index i) noexcept {
    assert(i >= head_ && i < end());
    return data_[static_cast<std::size_t>(i - base_)];
  }
  const T& operator[](Index i) const noexcept {
    assert(i >= head_ && i < end());
    return data_[static_cast<std::size_t>(i - base_)];
  }
  T& back() noexcept { return data_.back(); }

  void push_back(const T& v) { data_.push_back(v); }
  // Raw storage for appending in bulk (state snapshots write straight into it).
  std::vector<T>& storage() noexcept { return data_; }
  T* at_ptr(Index i) noexcept { return data_.data() + static_cast<std::size_t>(i - base_); }

  void truncate(Index new_end) noexcept {
    assert(new_end >= head_ && new_end <= end());
    data_.resize(static_cast<std::size_t>(new_end - base_));
  }

  void drop_front(Index new_begin) {
    assert(new_begin >= head_ && new_begin <= end());
    head_ = new_begin;
    const std::size_t dead = static_cast<std::size_t>(head_ - base_);
    // Compact once the dead prefix outweighs the live part: amortised O(1) per element, and the
    // storage stays within about twice what is live plus a page.
    if (dead >= kMinCompact && dead * 2 >= data_.size()) {
      data_.erase(data_.begin(), data_.begin() + static_cast<std::ptrdiff_t>(dead));
      base_ = head_;
    }
  }

  std::size_t live_bytes() const noexcept { return size() * sizeof(T); }

 private:
  // A page's worth: an LP's logs hold a GVT round or so of entries each, and a fixed 1024 entries
  // would keep several times that (3-7 MB over PHOLD's 32-64 LPs) resident for nothing.
  static constexpr std::size_t kMinCompact = 4096 / sizeof(T) > 16 ? 4096 / sizeof(T) : 16;
  std::vector<T> data_;
  Index base_ = 0;  // logical index of data_[0]
  Index head_ = 0;  // first live element
};

}  // namespace uavwarp::detail
