// mm1 [MODE [THREADS [LPS [SEED [END]]]]]: runs the Jackson network through uavwarp::run and
// prints the fingerprint and the mean time in system. The numbers it prints do not depend on
// MODE, THREADS or LPS; only the statistics of the run itself (rollbacks, wall time) do.
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <string_view>

#include "mm1.hpp"
#include "uavwarp/digest.hpp"
#include "uavwarp/run.hpp"

namespace {

constexpr const char* kUsage =
    "usage: mm1 [MODE [THREADS [LPS [SEED [END]]]]]\n"
    "  MODE     sequential | lockstep | optimistic (default sequential)\n"
    "  THREADS  worker threads (default 1; 0 = all cores)\n"
    "  LPS      logical processes (default 0 = automatic)\n"
    "  SEED     run seed (default 1)\n"
    "  END      end time (default 1000; the first tenth is warm-up)\n";

bool parse_mode(std::string_view s, uavwarp::Mode& m) {
  for (auto candidate :
       {uavwarp::Mode::sequential, uavwarp::Mode::lockstep, uavwarp::Mode::optimistic}) {
    if (s == uavwarp::to_string(candidate)) {
      m = candidate;
      return true;
    }
  }
  return false;
}

// strtoull/strtod accept trailing garbage and signs silently: refuse both.
bool parse_uint(const char* s, std::uint64_t& out) {
  char* end = nullptr;
  if (*s == '-' || *s == '+') return false;
  out = std::strtoull(s, &end, 10);
  return *s != '\0' && *end == '\0';
}
bool parse_double(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return *s != '\0' && *end == '\0';
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 6 ||
      (argc > 1 && (std::string_view(argv[1]) == "-h" || std::string_view(argv[1]) == "--help"))) {
    std::fputs(kUsage, argc > 6 ? stderr : stdout);
    return argc > 6 ? 2 : 0;
  }
  uavwarp::RunOptions options;
  std::uint64_t threads = 1, lps = 0, seed = 1;
  double end = 1000.0;
  if ((argc > 1 && !parse_mode(argv[1], options.mode)) ||
      (argc > 2 && !parse_uint(argv[2], threads)) || (argc > 3 && !parse_uint(argv[3], lps)) ||
      (argc > 4 && !parse_uint(argv[4], seed)) ||
      (argc > 5 && !(parse_double(argv[5], end) && end > 0))) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  options.threads = static_cast<unsigned>(threads);
  options.lps = static_cast<unsigned>(lps);
  options.seed = seed;
  options.end_time = end;

  mm1::Params params;
  params.warmup = end / 10;
  try {
    mm1::Network model(params);
    // uavwarp::run only runs: the steps a front end adds around it (Model::prepare,
    // open_outputs, after_run) are this program's to call, and this model needs none of them.
    const uavwarp::RunStats stats = uavwarp::run(model, options);
    std::printf("mode %s  threads %u  lps %u  seed %" PRIu64 "  end %g\n",
                std::string(uavwarp::to_string(stats.mode)).c_str(), stats.threads, stats.lps,
                stats.seed, stats.end_time);
    std::printf("fingerprint %s\n", uavwarp::to_hex(stats.fingerprint).c_str());
    // %.17g: every digit, so two runs can be compared exactly.
    std::printf("jobs %" PRIu64 "  mean time in system %.17g  (Jackson: %.6g)\n", model.jobs(),
                model.mean_time_in_system(), model.theory());
    std::printf("events committed %" PRIu64 "  rolled back %" PRIu64 "  rollbacks %" PRIu64
                "  wall %.3f s\n",
                stats.events_committed, stats.events_rolled_back, stats.rollbacks,
                stats.wall_seconds);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mm1: %s\n", e.what());
    return 3;
  }
  return 0;
}
