// The live feed: a TCP server on feed.listen that external vehicles connect to (docs/feed.md).
// One thread polls the listening socket and every connection; each checked line from a vehicle
// is posted to the run's ExternalInputs (which gives it its time) and appended to the recording
// (feed.jsonl), and what the simulation commits for a vehicle is written back to it. A bad line
// is dropped with an error to the vehicle and on stderr; a vehicle that disconnects, floods past
// feed.max_rate for long, or sends a line longer than 64 KiB is cut off and marked lost. Nothing
// a vehicle sends can stop the run.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include "uav/scenario/params.hpp"
#include "uav/scenario/scenario.hpp"

#include "uavwarp/external.hpp"

namespace uavwarp::uav::feed {

class FeedServer {
 public:
  // Listens on params.host:port (throws std::runtime_error naming feed.listen when it cannot)
  // and records to `recording` (empty: not recorded).
  FeedServer(const Scenario& sc, const FeedParams& params, ExternalInputs& inputs,
             const std::string& recording);
  ~FeedServer();
  FeedServer(const FeedServer&) = delete;
  FeedServer& operator=(const FeedServer&) = delete;

  // The port it listens on (feed.listen's, or the one the system chose for port 0).
  std::uint16_t port() const { return port_; }
  // From the thread that delivers committed output: one line to vehicle slot `vehicle`.
  void send(std::uint32_t vehicle, std::string line);
  // At the run's end: tells every connected vehicle (an "end" line), sends what is waiting, and
  // closes; the recording is complete from here.
  void finish(const std::string& status);

  // Counts, for the summary and the tests: inputs posted, lines dropped (rejected or over the
  // rate), vehicles lost.
  std::uint64_t posted() const { return posted_.load(); }
  std::uint64_t dropped() const { return dropped_.load(); }
  std::uint64_t lost() const { return lost_.load(); }

 private:
  struct Connection;
  void loop();
  void accept_one();
  void read_from(Connection& c);
  void handle_line(Connection& c, std::string_view line);
  void reject(Connection& c, const std::string& why);
  void cut_off(Connection& c, const std::string& why);
  template <class M>
  void post(Connection& c, const M& m, const nlohmann::json& msg);
  void flush_writes(Connection& c);
  void wake();

  const Scenario& sc_;
  const FeedParams params_;
  ExternalInputs& inputs_;
  int listen_fd_ = -1;
  int wake_fd_ = -1;  // an eventfd: send() and finish() wake the poll
  std::uint16_t port_ = 0;
  std::FILE* recording_ = nullptr;
  std::vector<std::unique_ptr<Connection>> connections_;  // the thread's
  std::uint32_t next_slot_ = 0;                           // slots are never given twice
  std::mutex out_mu_;
  std::vector<std::vector<std::string>> outgoing_;  // by slot, under out_mu_
  std::atomic<bool> stop_{false};
  std::atomic<bool> finishing_{false};
  std::string end_status_;  // under out_mu_
  std::atomic<std::uint64_t> posted_{0}, dropped_{0}, lost_{0};
  std::thread thread_;
};

}  // namespace uavwarp::uav::feed
