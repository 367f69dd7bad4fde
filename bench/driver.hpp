// What the bench drivers (bench_phold, bench_uav) share: list flags, medians, and running one
// repetition in a child process, so that a crash or a timeout becomes a failed row and peak RSS
// describes that run alone.
#pragma once

#include <sched.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <type_traits>
#include <vector>

#include "uavwarp/run.hpp"

namespace uavwarp::bench {

// The driver's usage message; it exits.
using Usage = void (*)(const std::string& why);

inline std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  for (std::size_t at = 0; at <= s.size();) {
    const std::size_t comma = std::min(s.find(',', at), s.size());
    out.push_back(s.substr(at, comma - at));
    at = comma + 1;
  }
  return out;
}

inline std::vector<unsigned> parse_uints(const std::string& s, Usage usage) {
  std::vector<unsigned> out;
  for (const std::string& w : split(s)) {
    char* end = nullptr;
    const unsigned long v = std::strtoul(w.c_str(), &end, 10);
    if (w.empty() || *end != '\0') usage("not a list of integers: " + s);
    out.push_back(static_cast<unsigned>(v));
  }
  return out;
}

inline std::vector<Mode> parse_modes(const std::string& s, Usage usage) {
  std::vector<Mode> out;
  for (const std::string& w : split(s)) {
    const std::size_t before = out.size();
    for (Mode m : {Mode::sequential, Mode::lockstep, Mode::optimistic})
      if (w == to_string(m)) out.push_back(m);
    if (out.size() == before) usage("unknown mode: " + w);
  }
  return out;
}

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Runs work(sample) in a forked child and returns the sample it sent back through a pipe.
// Sample is a trivially copyable struct with `bool ok` and `char error[]`; an exception in the
// child, a crash, a non-zero exit or the timeout (seconds, 0 = none) comes back as ok = false
// with the reason in error.
template <class Sample, class Work>
Sample run_in_child(unsigned timeout, Work&& work) {
  static_assert(std::is_trivially_copyable_v<Sample>);
  int fd[2];
  std::fflush(nullptr);  // the child must not inherit unflushed output
  if (pipe(fd) != 0) std::perror("pipe"), std::exit(1);
  const pid_t pid = fork();
  if (pid < 0) std::perror("fork"), std::exit(1);
  Sample s;
  if (pid == 0) {
    close(fd[0]);
    if (timeout > 0) alarm(timeout);
    try {
      work(s);
    } catch (const std::exception& e) {
      s.ok = false;
      std::snprintf(s.error, sizeof s.error, "%s", e.what());
    }
    for (std::size_t put = 0; put < sizeof s;) {
      const ssize_t n = write(fd[1], reinterpret_cast<const char*>(&s) + put, sizeof s - put);
      if (n <= 0) break;
      put += static_cast<std::size_t>(n);
    }
    _exit(0);
  }
  close(fd[1]);
  std::size_t got = 0;
  for (ssize_t n;
       got < sizeof s && (n = read(fd[0], reinterpret_cast<char*>(&s) + got, sizeof s - got)) > 0;)
    got += static_cast<std::size_t>(n);
  close(fd[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (got == sizeof s) return s;
  s = Sample{};
  const int sig = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
  if (sig == SIGALRM)
    std::snprintf(s.error, sizeof s.error, "timed out after %u s", timeout);
  else if (sig != 0)
    std::snprintf(s.error, sizeof s.error, "crashed: %s", strsignal(sig));
  else
    std::snprintf(s.error, sizeof s.error, "exited with status %d", WEXITSTATUS(status));
  return s;
}

// The median of a[i] / b[i]: each repetition of a configuration against the baseline's
// repetition of the same round (the drivers interleave their repetitions by round).
inline double paired_median(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> r;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) r.push_back(a[i] / b[i]);
  return median(r);
}

// How fast each core runs a fixed arithmetic loop right now, in millions of iterations per second,
// measured with this thread pinned to it in turn. On a shared virtual machine the cores need not
// run at the same speed, nor at the same speed for long (on the development VM one core was
// found 25% slower than the other for a while): a ratio against sequential is only meaningful
// next to this line.
inline std::vector<double> core_speeds() {
  std::vector<double> out;
  cpu_set_t old;
  if (sched_getaffinity(0, sizeof old, &old) != 0) return out;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (!CPU_ISSET(c, &old)) continue;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(c, &one);
    if (sched_setaffinity(0, sizeof one, &one) != 0) continue;
    constexpr long kIterations = 20'000'000;
    volatile double sink = 0;
    const auto t0 = std::chrono::steady_clock::now();
    double s = 0;
    for (long i = 1; i < kIterations; ++i) s += std::log1p(1.0 / static_cast<double>(i));
    sink = s;
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.push_back(static_cast<double>(kIterations) / secs / 1e6);
    (void)sink;
  }
  sched_setaffinity(0, sizeof old, &old);
  return out;
}

inline void print_core_speeds(const char* when) {
  std::printf("core speed check (%s, M iterations/s per core):", when);
  for (double v : core_speeds()) std::printf(" %.0f", v);
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace uavwarp::bench
