// The checkpoint file: an 8-byte magic, the header (Cereal's portable binary archive: the integers
// and doubles read the same on a machine of the other byte order), the body's size and checksum,
// then the body (the same archive). The actors' states and the events' payloads are the bytes
// the model gave (a trivially copyable state or message is in host byte order).
#include "uavwarp/checkpoint.hpp"

#include <cereal/archives/portable_binary.hpp>
#include <cereal/types/string.hpp>
#include <cereal/types/vector.hpp>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include "uavwarp/digest.hpp"
#include "uavwarp/output.hpp"
#include "uavwarp/version.hpp"

namespace uavwarp {

namespace {

constexpr char kMagic[8] = {'U', 'A', 'V', 'W', 'C', 'K', 'P', 'T'};

template <class Archive>
void bytes(Archive& ar, std::vector<std::byte>& v) {
  std::uint64_t n = v.size();
  ar(n);
  if constexpr (Archive::is_loading::value) v.resize(n);
  if (n != 0) ar(cereal::binary_data(v.data(), n));
}

template <class Archive>
void header_fields(Archive& ar, CheckpointHeader& h) {
  ar(h.format, h.version, h.model, h.config_digest, h.sequence, h.time, h.end_time);
}

template <class Archive>
void stats_fields(Archive& ar, RunStats& s) {
  ar(s.events_committed, s.events_processed, s.events_rolled_back, s.rollbacks, s.primary_rollbacks,
     s.secondary_rollbacks, s.anti_messages, s.gvt_rounds, s.throttle_rounds, s.lp_migrations,
     s.gvt_violations, s.events_coasted, s.events_safe, s.safe_horizon_violations,
     s.events_committed_early, s.wall_seconds);
  std::uint64_t lps = s.per_lp.size();
  ar(lps);
  if constexpr (Archive::is_loading::value) s.per_lp.resize(lps);
  for (LpStats& l : s.per_lp) ar(l.committed, l.processed, l.rolled_back, l.rollbacks);
  std::uint64_t causes = s.rollback_causes.size();
  ar(causes);
  if constexpr (Archive::is_loading::value) s.rollback_causes.resize(causes);
  for (RollbackCause& c : s.rollback_causes) ar(c.type, c.primary, c.secondary);
}

template <class Archive>
void body_fields(Archive& ar, Checkpoint& cp) {
  ar(cp.time);
  std::uint64_t n = cp.actors.size();
  ar(n);
  if constexpr (Archive::is_loading::value) cp.actors.resize(n);
  for (auto& a : cp.actors) {
    ar(a.send_seq, a.rng_counter);
    bytes(ar, a.state);
  }
  ar(cp.fingerprint);
  n = cp.pending.size();
  ar(n);
  if constexpr (Archive::is_loading::value) cp.pending.resize(n);
  for (PendingEvent& e : cp.pending) {
    ar(e.key.time, e.key.gen, e.key.src, e.key.seq, e.dst, e.type, e.digest);
    bytes(ar, e.payload);
  }
  stats_fields(ar, cp.stats);
  bytes(ar, cp.model_outputs);
  ar(cp.message_log_bytes, cp.profile_bytes);
}

// An ostream's buffer that appends to a string.
class AppendBuf : public std::streambuf {
 public:
  explicit AppendBuf(std::string& s) : s_(s) {}

 protected:
  std::streamsize xsputn(const char* p, std::streamsize n) override {
    s_.append(p, static_cast<std::size_t>(n));
    return n;
  }
  int_type overflow(int_type c) override {
    if (c != traits_type::eof()) s_.push_back(static_cast<char>(c));
    return c;
  }

 private:
  std::string& s_;
};

std::uint64_t checksum(std::string_view body) {
  return Digest().add_bytes(std::as_bytes(std::span(body.data(), body.size()))).value();
}

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CheckpointError(path + ": cannot open: " + std::strerror(errno));
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw CheckpointError(path + ": cannot read: " + std::strerror(errno));
  return s;
}

// Parses the magic and the header; `at` ends where the body's size field begins.
CheckpointHeader parse_header(const std::string& path, const std::string& file, std::size_t& at) {
  if (file.size() < sizeof kMagic || std::memcmp(file.data(), kMagic, sizeof kMagic) != 0)
    throw CheckpointError(path + ": not a uavwarp checkpoint (no checkpoint header)");
  std::istringstream in(file.substr(sizeof kMagic));
  CheckpointHeader h;
  try {
    cereal::PortableBinaryInputArchive ar(in);
    header_fields(ar, h);
  } catch (const std::exception&) {
    throw CheckpointError(path + ": truncated checkpoint (the header is cut short)");
  }
  if (h.format != kCheckpointFormat)
    throw CheckpointError(path + ": checkpoint format " + std::to_string(h.format) +
                          ", this build reads format " + std::to_string(kCheckpointFormat));
  if (h.version != kVersion)
    throw CheckpointError(path + ": written by uavwarp " + h.version + ", this is uavwarp " +
                          kVersion + ": resume it with the version that wrote it");
  at = sizeof kMagic + static_cast<std::size_t>(in.tellg());
  return h;
}

}  // namespace

void write_checkpoint(const std::string& path, const CheckpointHeader& header,
                      const Checkpoint& cp) {
  // Built in one string sized up front, the body's checksum patched in after: a checkpoint of
  // large.toml is 21 MB, and each extra copy of it cost 10-20 ms here.
  std::size_t estimate = 4096 + cp.model_outputs.size() + 8 * cp.fingerprint.size();
  for (const auto& a : cp.actors) estimate += 32 + a.state.size();
  for (const auto& e : cp.pending) estimate += 64 + e.payload.size();
  std::string file;
  file.reserve(estimate);
  file.append(kMagic, sizeof kMagic);
  AppendBuf buf(file);
  std::ostream out(&buf);
  {
    cereal::PortableBinaryOutputArchive ar(out);
    CheckpointHeader h = header;
    header_fields(ar, h);
  }
  const auto tail = [](std::uint64_t size, std::uint64_t sum) {
    std::string t;
    AppendBuf b(t);
    std::ostream os(&b);
    cereal::PortableBinaryOutputArchive ar(os);
    ar(size, sum);
    return t;
  };
  const std::size_t tail_at = file.size();
  file += tail(0, 0);  // the same size as the real one: two fixed-width integers
  const std::size_t body_at = file.size();
  {
    cereal::PortableBinaryOutputArchive ar(out);
    body_fields(ar, const_cast<Checkpoint&>(cp));  // saving: the fields are only read
  }
  const std::string_view body = std::string_view(file).substr(body_at);
  const std::string t = tail(body.size(), checksum(body));
  file.replace(tail_at, t.size(), t);
  OutputStatus status;
  if (!write_file_atomically(path, file, status)) throw OutputError(*status.first());
}

namespace detail {

std::vector<std::byte> encode_checkpoint(const Checkpoint& cp) {
  std::string body;
  {
    AppendBuf buf(body);
    std::ostream out(&buf);
    cereal::PortableBinaryOutputArchive ar(out);
    body_fields(ar, const_cast<Checkpoint&>(cp));  // saving: the fields are only read
  }
  const auto* p = reinterpret_cast<const std::byte*>(body.data());
  return std::vector<std::byte>(p, p + body.size());
}

Checkpoint decode_checkpoint(std::span<const std::byte> bytes) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  Checkpoint cp;
  cereal::PortableBinaryInputArchive ar(in);
  body_fields(ar, cp);
  return cp;
}

}  // namespace detail

CheckpointHeader read_checkpoint_header(const std::string& path) {
  const std::string file = read_all(path);
  std::size_t at = 0;
  return parse_header(path, file, at);
}

std::pair<CheckpointHeader, Checkpoint> read_checkpoint(const std::string& path) {
  const std::string file = read_all(path);
  std::size_t at = 0;
  CheckpointHeader h = parse_header(path, file, at);
  std::istringstream in(file.substr(at));
  Checkpoint cp;
  try {
    cereal::PortableBinaryInputArchive ar(in);
    std::uint64_t size = 0, sum = 0;
    ar(size, sum);
    const std::size_t body_at = static_cast<std::size_t>(in.tellg());
    if (file.size() - at - body_at != size)
      throw CheckpointError(path + ": truncated checkpoint (" +
                            std::to_string(file.size() - at - body_at) + " of " +
                            std::to_string(size) + " body bytes)");
    if (checksum(std::string_view(file).substr(at + body_at)) != sum)
      throw CheckpointError(path + ": corrupt checkpoint (its checksum does not match)");
    cereal::PortableBinaryInputArchive body(in);  // the body is an archive of its own
    body_fields(body, cp);
  } catch (const CheckpointError&) {
    throw;
  } catch (const std::exception&) {
    throw CheckpointError(path + ": truncated checkpoint (the body is cut short)");
  }
  if (cp.time != h.time)
    throw CheckpointError(path + ": corrupt checkpoint (its header and body disagree)");
  return {std::move(h), std::move(cp)};
}

}  // namespace uavwarp
