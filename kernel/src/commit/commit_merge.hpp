// Committed output from several workers, merged into one stream in event-key order.
//
// Each worker hands over batches of records it committed below some GVT; a worker's batches are
// sorted and increasing. The merger may deliver a record only once every worker has reported a
// GVT above it, so it keeps what it cannot deliver yet.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <span>
#include <utility>
#include <vector>

#include "executor.hpp"
#include "uavwarp/model.hpp"

namespace uavwarp::detail {

// How a record sits in a byte buffer: this header, then `len` bytes, padded to 8.
struct RecordHeader {
  EventKey key;
  ActorId actor;
  ChannelId channel;
  std::uint16_t unused = 0;
  std::uint32_t len;
  std::uint32_t unused2 = 0;
};
static_assert(sizeof(RecordHeader) % 8 == 0);

inline std::size_t record_span(std::uint32_t len) {
  return sizeof(RecordHeader) + ((len + 7u) & ~std::size_t{7});
}

// Writes a record (header, then h.len bytes of data) at `at`, which has record_span(h.len) bytes;
// the padding is left as it was.
inline void write_record(std::byte* at, const RecordHeader& h, const std::byte* data) {
  std::memcpy(at, &h, sizeof h);
  if (h.len) std::memcpy(at + sizeof h, data, h.len);
}

// Bytes that grow without being zeroed first: append_record() writes every byte it adds, and a
// std::vector<std::byte>'s resize() zero-filled each record before it was written (an
// out-of-line call and a memset per record: 0.7% of optimistic T=1's instructions on large.toml,
// where every UAV tick emits a frame).
template <class T>
struct UninitializedAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitializedAllocator<U>;
  };
  UninitializedAllocator() = default;
  template <class U>
  UninitializedAllocator(const UninitializedAllocator<U>&) noexcept {}
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;  // default-initialised: left as it is
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
using RecordBytes = std::vector<std::byte, UninitializedAllocator<std::byte>>;

inline void append_record(RecordBytes& buf, const RecordHeader& h, const std::byte* data) {
  const std::size_t at = buf.size();
  const std::size_t span = record_span(h.len);
  buf.resize(at + span);
  std::byte* p = buf.data() + at;
  // Zero padding (batches leave the process, and the same run ships the same bytes): any padding
  // lies in the record's last word, zeroed first with one store; what is written next covers the
  // rest of it.
  std::memset(p + span - 8, 0, 8);
  write_record(p, h, data);
}

// A run of records in key order.
struct RecordBatch {
  RecordBytes data;
  std::vector<std::uint64_t> order;  // offsets into data, sorted by key
  void clear() {
    data.clear();
    order.clear();
  }
  const RecordHeader& header(std::size_t i) const {
    return *reinterpret_cast<const RecordHeader*>(data.data() + order[i]);
  }
};

// Delivers every record of `batches` (each sorted by key) in key order, in place: lock-step's
// per-window merge, where every record is deliverable at once and nothing needs keeping. `next`
// is the caller's scratch (one cursor per batch), kept for its capacity.
inline void deliver_merged(std::span<const RecordBatch* const> batches,
                           std::vector<std::size_t>& next, CommitSink& sink) {
  const std::size_t n = batches.size();
  next.assign(n, 0);
  for (;;) {
    std::size_t best = n;
    for (std::size_t s = 0; s < n; ++s) {
      if (next[s] >= batches[s]->order.size()) continue;
      if (best == n || batches[s]->header(next[s]).key < batches[best]->header(next[best]).key)
        best = s;
    }
    if (best == n) return;
    const RecordBatch& b = *batches[best];
    const RecordHeader& h = b.header(next[best]);
    const std::byte* bytes = b.data.data() + b.order[next[best]] + sizeof(RecordHeader);
    sink.deliver({h.key, h.actor, h.channel, {bytes, h.len}});
    ++next[best];
  }
}

class CommitMerger {
 public:
  explicit CommitMerger(std::size_t sources) : pending_(sources), next_(sources, 0) {}

  // Appends a sorted batch from `source`.
  void add(std::size_t source, const RecordBatch& b) {
    auto& p = pending_[source];
    const std::uint64_t base = p.data.size();
    p.data.insert(p.data.end(), b.data.begin(), b.data.end());
    for (std::uint64_t off : b.order) p.order.push_back(base + off);
  }

  // Appends records laid end to end in key order (what another process ships, take_below's
  // data) from `source`, without building a batch first.
  void add_packed(std::size_t source, std::span<const std::byte> records) {
    auto& p = pending_[source];
    const std::uint64_t base = p.data.size();
    p.data.insert(p.data.end(), records.begin(), records.end());
    for (std::size_t at = 0; at < records.size();) {
      p.order.push_back(base + at);
      at += record_span(reinterpret_cast<const RecordHeader*>(records.data() + at)->len);
    }
  }

  // Delivers, in key order, every record with time < bound.
  void deliver_below(Time bound, CommitSink& sink) {
    merge_below(bound, [&](const RecordHeader& h, const std::byte* bytes) {
      sink.deliver({h.key, h.actor, h.channel, {bytes, h.len}});
    });
  }
  // The same records, appended in key order to `out` (a process that ships them to rank 0).
  void take_below(Time bound, RecordBatch& out) {
    merge_below(bound, [&](const RecordHeader& h, const std::byte* bytes) {
      out.order.push_back(out.data.size());
      append_record(out.data, h, bytes);
    });
  }

 private:
  template <class F>
  void merge_below(Time bound, F&& take) {
    for (;;) {
      std::size_t best = pending_.size();
      for (std::size_t s = 0; s < pending_.size(); ++s) {
        if (next_[s] >= pending_[s].order.size()) continue;
        const auto& h = pending_[s].header(next_[s]);
        if (!(h.key.time < bound)) continue;
        if (best == pending_.size() || h.key < pending_[best].header(next_[best]).key) best = s;
      }
      if (best == pending_.size()) break;
      const auto& p = pending_[best];
      const auto& h = p.header(next_[best]);
      const std::byte* bytes = p.data.data() + p.order[next_[best]] + sizeof(RecordHeader);
      take(h, bytes);
      ++next_[best];
    }
    compact();
  }

  // Drops delivered records. A batch's order is sorted by key, not by position in data (a
  // worker appends LP by LP, then sorts), so the survivors are copied out in key order.
  void compact() {
    for (std::size_t s = 0; s < pending_.size(); ++s) {
      auto& p = pending_[s];
      const std::size_t done = next_[s];
      if (done == 0) continue;
      if (done == p.order.size()) {
        p.clear();
      } else if (done * 2 >= p.order.size()) {
        scratch_.clear();
        for (std::size_t i = done; i < p.order.size(); ++i) {
          const auto& h = p.header(i);
          scratch_.order.push_back(scratch_.data.size());
          append_record(scratch_.data, h, p.data.data() + p.order[i] + sizeof(RecordHeader));
        }
        std::swap(p, scratch_);
      } else {
        continue;
      }
      next_[s] = 0;
    }
  }

  std::vector<RecordBatch> pending_;
  std::vector<std::size_t> next_;
  RecordBatch scratch_;
};

}  // namespace uavwarp::detail
