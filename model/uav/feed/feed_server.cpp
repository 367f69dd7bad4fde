#include "uav/feed/feed_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

#include "uav/feed/feed_protocol.hpp"

namespace uavwarp::uav::feed {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

constexpr std::size_t kMaxOutgoing = 4 << 20;  // bytes waiting for a slow vehicle

std::string peer_name(const sockaddr_in& a) {
  char buf[INET_ADDRSTRLEN] = "?";
  inet_ntop(AF_INET, &a.sin_addr, buf, sizeof buf);
  return std::string(buf) + ":" + std::to_string(ntohs(a.sin_port));
}

}  // namespace

struct FeedServer::Connection {
  int fd = -1;
  std::string peer;
  std::int64_t slot = -1;  // given at hello
  std::string id;
  double last_time = -1e300;
  std::string in, out;
  bool closing = false;  // close once `out` is written
  bool closed = false;
  bool left = false;  // said bye, or was marked lost
  double tokens = 0;
  Clock::time_point refilled = Clock::now();
  std::uint64_t over_rate = 0;
  Clock::time_point over_logged{};
  bool out_full_logged = false;
  std::string name() const {
    return slot >= 0 ? "vehicle '" + id + "' (slot " + std::to_string(slot) + ", " + peer + ")"
                     : "connection " + peer;
  }
};

FeedServer::FeedServer(const Scenario& sc, const FeedParams& params, ExternalInputs& inputs,
                       const std::string& recording)
    : sc_(sc), params_(params), inputs_(inputs), outgoing_(params.vehicles) {
  auto fail = [&](const std::string& what) {
    const std::string why = std::strerror(errno);
    if (listen_fd_ >= 0) ::close(listen_fd_);
    if (wake_fd_ >= 0) ::close(wake_fd_);
    throw std::runtime_error("feed.listen = \"" + params.listen + "\": " + what + ": " + why);
  };
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) fail("cannot make a socket");
  const int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(params.port);
  inet_pton(AF_INET, params.host.c_str(), &addr.sin_addr);
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0)
    fail("cannot listen there");
  if (::listen(listen_fd_, 16) != 0) fail("cannot listen there");
  socklen_t len = sizeof addr;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) fail("cannot make an eventfd");
  if (!recording.empty()) {
    recording_ = std::fopen(recording.c_str(), "w");
    if (recording_ == nullptr) fail("cannot create the recording " + recording);
  }
  thread_ = std::thread([this] { loop(); });
}

FeedServer::~FeedServer() {
  stop_ = true;
  wake();
  if (thread_.joinable()) thread_.join();
  for (auto& c : connections_)
    if (c->fd >= 0) ::close(c->fd);
  if (listen_fd_ >= 0) ::close(listen_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
  if (recording_ != nullptr) std::fclose(recording_);
}

void FeedServer::wake() {
  const std::uint64_t one = 1;
  [[maybe_unused]] const auto n = ::write(wake_fd_, &one, sizeof one);
}

void FeedServer::send(std::uint32_t vehicle, std::string line) {
  if (vehicle >= outgoing_.size()) return;
  {
    std::lock_guard lock(out_mu_);
    outgoing_[vehicle].push_back(std::move(line));
  }
  wake();
}

void FeedServer::finish(const std::string& status) {
  {
    std::lock_guard lock(out_mu_);
    end_status_ = status;
  }
  finishing_ = true;
  wake();
  if (thread_.joinable()) thread_.join();
  if (recording_ != nullptr) {
    std::fclose(recording_);
    recording_ = nullptr;
  }
  std::fprintf(stderr,
               "uavwarp: feed: %u vehicle(s) connected, %llu inputs taken, %llu lines dropped, "
               "%llu vehicle(s) lost\n",
               next_slot_, static_cast<unsigned long long>(posted_.load()),
               static_cast<unsigned long long>(dropped_.load()),
               static_cast<unsigned long long>(lost_.load()));
}

void FeedServer::loop() {
  std::vector<pollfd> fds;
  Clock::time_point finish_by{};
  bool ending = false;
  while (!stop_) {
    // What the simulation committed for the vehicles, and the end of the run.
    {
      std::lock_guard lock(out_mu_);
      for (auto& c : connections_) {
        if (c->slot < 0 || c->closed) continue;
        for (std::string& line : outgoing_[static_cast<std::size_t>(c->slot)]) {
          if (c->out.size() + line.size() > kMaxOutgoing) {
            ++dropped_;
            if (!c->out_full_logged)
              std::fprintf(stderr, "uavwarp: feed: %s reads too slowly; lines to it dropped\n",
                           c->name().c_str());
            c->out_full_logged = true;
            continue;
          }
          c->out += line;
          c->out += '\n';
        }
      }
      for (auto& q : outgoing_) q.clear();
      if (finishing_ && !ending) {
        ending = true;
        finish_by = Clock::now() + std::chrono::seconds(2);
        for (auto& c : connections_) {
          c->out += format_end(end_status_) + "\n";
          c->closing = true;
        }
        ::close(listen_fd_);
        listen_fd_ = -1;
      }
    }
    if (ending) {
      bool written = true;
      for (auto& c : connections_) written = written && (c->closed || c->out.empty());
      if (written || Clock::now() > finish_by) break;
    }
    fds.clear();
    fds.push_back({wake_fd_, POLLIN, 0});
    if (listen_fd_ >= 0) fds.push_back({listen_fd_, POLLIN, 0});
    for (auto& c : connections_)
      fds.push_back({c->fd, static_cast<short>(POLLIN | (c->out.empty() ? 0 : POLLOUT)), 0});
    if (::poll(fds.data(), fds.size(), 100) < 0 && errno != EINTR) break;
    std::size_t i = 0;
    if (fds[i++].revents & POLLIN) {
      std::uint64_t n;
      [[maybe_unused]] const auto r = ::read(wake_fd_, &n, sizeof n);
    }
    if (listen_fd_ >= 0 && (fds[i++].revents & POLLIN)) accept_one();
    for (std::size_t k = 0; k < connections_.size() && i < fds.size(); ++k, ++i) {
      Connection& c = *connections_[k];
      if (c.fd != fds[i].fd) break;  // accepted this pass: looked at next pass
      if (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) read_from(c);
      if (!c.closed) flush_writes(c);
    }
    for (auto it = connections_.begin(); it != connections_.end();) {
      if ((*it)->closed) {
        ::close((*it)->fd);
        it = connections_.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (auto& c : connections_) {
    ::close(c->fd);
    c->fd = -1;
  }
  connections_.clear();
}

void FeedServer::accept_one() {
  sockaddr_in a{};
  socklen_t len = sizeof a;
  const int fd =
      ::accept4(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (fd < 0) return;
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  auto c = std::make_unique<Connection>();
  c->fd = fd;
  c->peer = peer_name(a);
  c->tokens = params_.max_rate;
  connections_.push_back(std::move(c));
}

void FeedServer::read_from(Connection& c) {
  char buf[16384];
  for (;;) {
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
    if (n > 0) {
      c.in.append(buf, static_cast<std::size_t>(n));
      std::size_t start = 0;
      for (std::size_t nl; (nl = c.in.find('\n', start)) != std::string::npos; start = nl + 1) {
        std::string_view line(c.in.data() + start, nl - start);
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (!line.empty() && !c.closing) handle_line(c, line);
        if (c.closed) return;
      }
      c.in.erase(0, start);
      if (c.in.size() > kMaxLine) {
        cut_off(c, "a line longer than 64 KiB");
        return;
      }
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    if (n < 0 && errno == EINTR) continue;
    cut_off(c, n == 0 ? "disconnected without bye"
                      : std::string("connection error: ") + std::strerror(errno));
    return;
  }
}

void FeedServer::handle_line(Connection& c, std::string_view line) {
  // The rate limit: a bucket of max_rate lines, refilled at max_rate per second.
  const auto now = Clock::now();
  c.tokens = std::min(
      params_.max_rate,
      c.tokens + std::chrono::duration<double>(now - c.refilled).count() * params_.max_rate);
  c.refilled = now;
  if (c.tokens < 1.0) {
    ++dropped_;
    ++c.over_rate;
    if (now - c.over_logged > std::chrono::seconds(1)) {
      c.over_logged = now;
      std::fprintf(stderr,
                   "uavwarp: feed: %s sends more than feed.max_rate = %g lines a second; %llu "
                   "dropped so far\n",
                   c.name().c_str(), params_.max_rate,
                   static_cast<unsigned long long>(c.over_rate));
      c.out += format_error("over the rate limit (feed.max_rate): lines dropped") + "\n";
    }
    return;
  }
  c.tokens -= 1.0;
  if (line.size() > kMaxLine) {
    cut_off(c, "a line longer than 64 KiB");
    return;
  }
  const json j = json::parse(line, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    reject(c, "malformed JSON");
    return;
  }
  if (c.left) {
    reject(c, "a message after bye");
    return;
  }
  const auto parsed = parse_message(j, sc_, c.slot >= 0, c.last_time);
  if (const auto* r = std::get_if<Rejected>(&parsed)) {
    reject(c, r->why);
    return;
  }
  const Inbound& in = std::get<Inbound>(parsed);
  if (const auto* h = std::get_if<Hello>(&in)) {
    if (next_slot_ >= params_.vehicles) {
      reject(c, "no free vehicle slot (feed.vehicles = " + std::to_string(params_.vehicles) + ")");
      c.closing = true;
      return;
    }
    c.slot = next_slot_++;
    c.id = h->id;
    c.out += format_welcome(sc_, static_cast<std::uint32_t>(c.slot)) + "\n";
    std::fprintf(stderr, "uavwarp: feed: %s connected (%s)\n", c.name().c_str(), h->kind.c_str());
    post(c, FeedHello{static_cast<std::uint32_t>(c.slot), 0},
         json{{"type", "hello"}, {"v", kVersion}, {"id", h->id}, {"kind", h->kind}});
  } else if (const auto* s = std::get_if<FeedState>(&in)) {
    c.last_time = s->time;
    post(c, *s, j);
  } else if (const auto* r = std::get_if<FeedRadio>(&in)) {
    post(c, *r, j);
  } else if (const auto* q = std::get_if<FeedRequest>(&in)) {
    post(c, *q, j);
  } else {  // bye
    c.left = true;
    post(c, FeedLeave{0, 0}, json{{"type", "bye"}});
    std::fprintf(stderr, "uavwarp: feed: %s said bye\n", c.name().c_str());
    c.closing = true;
  }
}

template <class M>
void FeedServer::post(Connection& c, const M& m, const json& msg) {
  const auto slot = static_cast<std::uint32_t>(c.slot);
  const PendingEvent e = inputs_.post(sc_.layout.external(slot), m);
  ++posted_;
  if (recording_ != nullptr) {
    const json rec{{"seq", e.key.seq}, {"t", e.key.time}, {"vehicle", slot}, {"msg", msg}};
    const std::string line = rec.dump(-1, ' ', false, json::error_handler_t::replace);
    std::fprintf(recording_, "%s\n", line.c_str());
    std::fflush(recording_);  // a run that dies keeps what it was given
  }
}

void FeedServer::reject(Connection& c, const std::string& why) {
  ++dropped_;
  std::fprintf(stderr, "uavwarp: feed: %s: %s; message dropped\n", c.name().c_str(), why.c_str());
  c.out += format_error(why + "; message dropped") + "\n";
}

void FeedServer::cut_off(Connection& c, const std::string& why) {
  if (c.slot >= 0 && !c.left) {
    c.left = true;
    ++lost_;
    post(c, FeedLeave{1, 0}, json{{"type", "lost"}, {"why", why}});
    std::fprintf(stderr, "uavwarp: feed: %s: %s; the vehicle is lost\n", c.name().c_str(),
                 why.c_str());
  }
  c.closed = true;
}

void FeedServer::flush_writes(Connection& c) {
  while (!c.out.empty()) {
    const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL);
    if (n > 0) {
      c.out.erase(0, static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    if (n < 0 && errno == EINTR) continue;
    cut_off(c, std::string("connection error: ") + std::strerror(errno));
    return;
  }
  if (c.closing) c.closed = true;
}

}  // namespace uavwarp::uav::feed
