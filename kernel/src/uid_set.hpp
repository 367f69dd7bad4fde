// A small open-addressing set of event uids (never 0): anti-messages whose positive twin is
// pending or has not arrived yet. Usually empty, so the hot path only tests size().
#pragma once

#include <cstdint>
#include <vector>

#include "uavwarp/digest.hpp"

namespace uavwarp::detail {

class UidSet {
 public:
  bool empty() const noexcept { return size_ == 0; }
  std::size_t size() const noexcept { return size_; }

  // Adds uid; false if it was already there.
  bool insert(std::uint64_t uid) {
    if ((size_ + tombs_ + 1) * 2 > slots_.size())
      rehash(slots_.empty() ? 64 : slots_.size() * (size_ * 4 > slots_.size() ? 2 : 1));
    std::size_t i = slot(uid);
    std::size_t tomb = kNone;
    while (slots_[i] != 0) {
      if (slots_[i] == uid) return false;
      if (slots_[i] == kTomb && tomb == kNone) tomb = i;
      i = (i + 1) & (slots_.size() - 1);
    }
    if (tomb != kNone) {
      i = tomb;
      --tombs_;
    }
    slots_[i] = uid;
    ++size_;
    return true;
  }

  // Removes uid; true if it was there.
  bool erase(std::uint64_t uid) noexcept {
    if (size_ == 0) return false;
    std::size_t i = slot(uid);
    while (slots_[i] != 0) {
      if (slots_[i] == uid) {
        slots_[i] = kTomb;
        --size_;
        ++tombs_;
        return true;
      }
      i = (i + 1) & (slots_.size() - 1);
    }
    return false;
  }

 private:
  static constexpr std::uint64_t kTomb = ~std::uint64_t{0};
  static constexpr std::size_t kNone = ~std::size_t{0};

  std::size_t slot(std::uint64_t uid) const noexcept {
    return static_cast<std::size_t>(mix64(uid)) & (slots_.size() - 1);
  }

  void rehash(std::size_t n) {
    std::vector<std::uint64_t> old;
    old.swap(slots_);
    slots_.assign(n, 0);
    size_ = tombs_ = 0;
    for (std::uint64_t u : old)
      if (u != 0 && u != kTomb) (void)insert(u);
  }

  std::vector<std::uint64_t> slots_;
  std::size_t size_ = 0;
  std::size_t tombs_ = 0;
};

}  // namespace uavwarp::detail
