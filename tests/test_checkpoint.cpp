// Checkpoints and resuming (RunOptions::checkpoint_every, RunOptions::resume, uavwarp resume): a
// run in segments commits what a whole run commits; a run resumed from any of its checkpoints, in
// another mode, thread and LP count, ends with the same fingerprint and byte-identical files; a
// checkpoint file that is damaged, truncated, of another version or another run is refused with
// its reason; and the CLI survives SIGKILL at any moment and SIGINT in every mode.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "cli_support.hpp"
#include "test_support.hpp"
#include "test_uav_support.hpp"
#include "uavwarp/checkpoint.hpp"
#include "uavwarp/version.hpp"

namespace uwtest {
namespace {

namespace fs = std::filesystem;
using uavtest::small_config;
using uavwarp::Checkpoint;
using uavwarp::CheckpointError;
using uavwarp::CheckpointHeader;
using uavwarp::Config;
using uavwarp::kCheckpointFormat;
using uavwarp::read_checkpoint;
using uavwarp::read_checkpoint_header;
using uavwarp::read_run_options;
using uavwarp::write_checkpoint;

// Optimistic with a wide window and many LPs rolls back (asserted below): the cut then has to
// leave no trace of the undone work in what it hands over.
using uavtest::Exec;
using uavtest::kExecs;

// Sanitizer builds (UAVWARP_TEST_SEEDS set) run one seed of each sweep: they are ~10x slower,
// and the release run sweeps the rest.
unsigned seeds(unsigned release) {
  return std::getenv("UAVWARP_TEST_SEEDS") != nullptr ? 1 : release;
}

std::vector<std::string> exec_keys(const Exec& e, std::uint64_t seed) {
  return {"run.seed=" + std::to_string(seed),
          std::string("kernel.mode=") + e.mode,
          "kernel.threads=" + std::to_string(e.threads),
          "kernel.lps=" + std::to_string(e.lps),
          "kernel.window=5",
          "metrics.mnt=1000"};
}

std::string name(const Exec& e) {
  return std::string(e.mode) + " T=" + std::to_string(e.threads) + " K=" + std::to_string(e.lps);
}

// Every file of dir but the run description (summary.json holds the kernel's statistics and the
// effective configuration, which name the mode).
std::map<std::string, std::string> files_of(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename() != "summary.json")
      out[e.path().filename().string()] = slurp(e.path());
  return out;
}

// The names of the files that differ between two runs' outputs, or are in one only.
std::string differing(const std::map<std::string, std::string>& a,
                      const std::map<std::string, std::string>& b) {
  std::string out;
  for (const auto& [f, text] : a)
    if (!b.count(f) || b.at(f) != text) out += f + " ";
  for (const auto& [f, text] : b)
    if (!a.count(f)) out += f + " (extra) ";
  return out;
}

struct UavRun {
  RunStats stats;
  std::vector<Checkpoint> checkpoints;
};

// small.toml with `keys`, its files in `dir`; resumed from `from` when given (dir then holds the
// files to cut back).
UavRun run_uav(const std::vector<std::string>& keys, const fs::path& dir,
               const Checkpoint* from = nullptr) {
  Config config = small_config(keys);
  RunOptions o = read_run_options(config);
  auto made = uavwarp::models::make_model(config, o);
  config.check_unknown();
  UavRun r;
  o.on_checkpoint = [&r](const Checkpoint& cp) { r.checkpoints.push_back(cp); };
  o.resume = from;
  if (from != nullptr)
    made->resume_outputs(dir.string(), from->model_outputs);
  else
    made->open_outputs(dir.string());
  made->prepare(o);
  r.stats = uavwarp::run(*made, o);
  made->after_run(r.stats);
  return r;
}

TEST(Checkpoints, ARunInSegmentsCommitsWhatAWholeRunCommitsInEveryMode) {
  for (std::uint64_t seed = 1; seed <= seeds(3); ++seed) {
    TempDir whole_dir;
    const UavRun whole = run_uav(exec_keys(kExecs[0], seed), whole_dir.path());
    ASSERT_TRUE(whole.checkpoints.empty());
    const auto want = files_of(whole_dir.path());
    for (const Exec& e : kExecs) {
      const std::string what = name(e) + " seed " + std::to_string(seed);
      auto keys = exec_keys(e, seed);
      keys.push_back("checkpoint.every=400");
      TempDir dir;
      const UavRun seg = run_uav(keys, dir.path());
      EXPECT_EQ(seg.stats.fingerprint, whole.stats.fingerprint) << what;
      EXPECT_EQ(seg.stats.events_committed, whole.stats.events_committed) << what;
      EXPECT_FALSE(seg.stats.interrupted) << what;
      EXPECT_EQ(differing(files_of(dir.path()), want), "") << what;
      // small.toml ends at 5000: a checkpoint at each multiple of 400 below it.
      ASSERT_EQ(seg.checkpoints.size(), 12u) << what;
      for (std::size_t i = 0; i < seg.checkpoints.size(); ++i)
        EXPECT_EQ(seg.checkpoints[i].time, 400.0 * static_cast<double>(i + 1)) << what;
      if (std::string(e.mode) == "optimistic" && e.lps == 16) {
        EXPECT_GT(seg.stats.rollbacks, 0u) << what << ": no rollback to prove the cut against";
      }
    }
  }
}

// The checkpoints a run takes are the same in every mode (the pending events and states of a
// sequential run at that time), and resuming from one, in another mode, thread and LP count,
// with the whole run's files to cut back, gives the whole run's fingerprint and files.
TEST(Checkpoints, ResumingFromAnyCheckpointInAnotherModeGivesTheWholeRun) {
  for (std::uint64_t seed = 1; seed <= seeds(2); ++seed) {
    TempDir whole_dir;
    const UavRun whole = run_uav(exec_keys(kExecs[0], seed), whole_dir.path());
    const auto want = files_of(whole_dir.path());
    std::vector<std::vector<Checkpoint>> taken;
    for (const Exec& e : kExecs) {
      auto keys = exec_keys(e, seed);
      keys.push_back("checkpoint.every=1000");
      TempDir dir;
      taken.push_back(run_uav(keys, dir.path()).checkpoints);
    }
    for (std::size_t x = 0; x < kExecs.size(); ++x) {
      ASSERT_EQ(taken[x].size(), taken[0].size());
      for (std::size_t k = 0; k < taken[x].size(); ++k) {
        const Checkpoint& a = taken[0][k];
        const Checkpoint& b = taken[x][k];
        const std::string what = name(kExecs[x]) + " checkpoint " + std::to_string(k);
        EXPECT_EQ(a.time, b.time) << what;
        EXPECT_EQ(a.fingerprint, b.fingerprint) << what;
        EXPECT_EQ(a.model_outputs, b.model_outputs) << what;
        ASSERT_EQ(a.pending.size(), b.pending.size()) << what;
        for (std::size_t i = 0; i < a.pending.size(); ++i) {
          EXPECT_TRUE(a.pending[i].key == b.pending[i].key) << what << ": pending event " << i;
          EXPECT_EQ(a.pending[i].dst, b.pending[i].dst) << what << ": pending event " << i;
          EXPECT_EQ(a.pending[i].digest, b.pending[i].digest) << what << ": pending event " << i;
          // (Payload bytes may differ in a message's padding, which nothing reads: the digest is
          // over its fields.)
          EXPECT_EQ(a.pending[i].payload.size(), b.pending[i].payload.size()) << what;
        }
        ASSERT_EQ(a.actors.size(), b.actors.size()) << what;
        for (std::size_t i = 0; i < a.actors.size(); ++i) {
          // (The state's bytes may differ in a struct's padding, which nothing reads; what the
          // state means is checked by resuming from it below.)
          EXPECT_TRUE(a.actors[i].state.size() == b.actors[i].state.size() &&
                      a.actors[i].send_seq == b.actors[i].send_seq &&
                      a.actors[i].rng_counter == b.actors[i].rng_counter)
              << what << ": actor " << i;
        }
      }
    }
    // Resume each checkpoint of the optimistic run with many LPs in the next execution along.
    const auto& from = taken[3];
    for (std::size_t k = 0; k < from.size(); ++k) {
      const Exec& e = kExecs[k % kExecs.size()];
      const std::string what = "checkpoint at " + std::to_string(from[k].time) + " resumed " +
                               name(e) + " seed " + std::to_string(seed);
      TempDir dir;
      for (const auto& [f, text] : want) {  // the whole run's files, longer than the checkpoint's
        std::ofstream out(dir.path() / f, std::ios::binary);
        out << text;
      }
      auto keys = exec_keys(e, seed);
      keys.push_back("checkpoint.every=1000");
      const UavRun resumed = run_uav(keys, dir.path(), &from[k]);
      EXPECT_EQ(resumed.stats.fingerprint, whole.stats.fingerprint) << what;
      EXPECT_EQ(resumed.stats.events_committed, whole.stats.events_committed) << what;
      EXPECT_EQ(differing(files_of(dir.path()), want), "") << what;
      EXPECT_EQ(resumed.checkpoints.size(), from.size() - k - 1) << what;
    }
  }
}

// PHOLD with its trace: remote events, lookahead 0 (zero-delay chains across the cut) and a
// positive one, in every mode that runs it.
TEST(Checkpoints, PholdResumesWithItsTraceAtLookaheadZeroAndAbove) {
  for (const double lookahead : {0.0, 0.1}) {
    phold::Params p;
    p.actors = 64;
    p.remote = 0.5;
    p.lookahead = lookahead;
    p.trace = true;
    for (std::uint64_t seed = 1; seed <= seeds(3); ++seed) {
      TempDir whole_dir;
      const RunStats whole =
          run_phold(p, options(Mode::sequential, 1, 1, 30.0, seed), whole_dir.str());
      const std::string want = slurp(whole_dir.path() / "phold-trace.csv");
      std::vector<Checkpoint> cps;
      RunOptions o = options(Mode::optimistic, 2, 8, 30.0, seed);
      o.checkpoint_every = 4.0;
      o.on_checkpoint = [&](const Checkpoint& cp) { cps.push_back(cp); };
      TempDir seg_dir;
      const RunStats seg = run_phold(p, o, seg_dir.str());
      const std::string what =
          "lookahead " + std::to_string(lookahead) + " seed " + std::to_string(seed);
      EXPECT_EQ(seg.fingerprint, whole.fingerprint) << what;
      EXPECT_EQ(slurp(seg_dir.path() / "phold-trace.csv"), want) << what;
      ASSERT_EQ(cps.size(), 7u) << what;
      for (std::size_t k = 0; k < cps.size(); ++k) {
        const Mode m = lookahead > 0 && k % 2 == 0 ? Mode::lockstep
                       : k % 3 == 0                ? Mode::sequential
                                                   : Mode::optimistic;
        RunOptions r = options(m, 2, 5, 30.0, seed);
        r.resume = &cps[k];
        TempDir dir;
        {
          std::ofstream out(dir.path() / "phold-trace.csv", std::ios::binary);
          out << want;
        }
        phold::PholdModel model(p);
        model.resume_outputs(dir.str(), cps[k].model_outputs);
        const RunStats s = uavwarp::run(model, r);
        EXPECT_EQ(s.fingerprint, whole.fingerprint) << what << " from " << cps[k].time;
        EXPECT_EQ(slurp(dir.path() / "phold-trace.csv"), want) << what << " from " << cps[k].time;
      }
    }
  }
}

// RunOptions::interrupt with checkpoints on: every mode ends at a clean cut (not at GVT with
// speculative states), hands that checkpoint over, and resuming it finishes the run.
TEST(Checkpoints, AnInterruptEndsAtACheckpointInEveryMode) {
  for (const Exec& e : kExecs) {
    for (std::uint64_t seed = 1; seed <= seeds(2); ++seed) {
      const std::string what = name(e) + " seed " + std::to_string(seed);
      TempDir whole_dir;
      const UavRun whole = run_uav(exec_keys(kExecs[0], seed), whole_dir.path());
      auto keys = exec_keys(e, seed);
      keys.push_back("checkpoint.every=100000");  // in segments, but only the interrupt's
      Config config = small_config(keys);
      RunOptions o = read_run_options(config);
      auto made = uavwarp::models::make_model(config, o);
      config.check_unknown();
      std::atomic<bool> flag{false};
      std::vector<Checkpoint> cps;
      o.interrupt = &flag;
      o.on_committed_message = [&flag](const uavwarp::CommittedMessage& m) {
        if (m.key.time >= 2000) flag.store(true);
      };
      o.on_checkpoint = [&](const Checkpoint& cp) { cps.push_back(cp); };
      TempDir dir;
      made->open_outputs(dir.str());
      const RunStats cut = uavwarp::run(*made, o);
      ASSERT_TRUE(cut.interrupted) << what;
      ASSERT_EQ(cps.size(), 1u) << what;
      EXPECT_EQ(cps[0].time, cut.gvt_reached) << what;
      EXPECT_GE(cut.gvt_reached, 2000.0) << what;
      // Resume sequentially into the cut run's files.
      auto rkeys = exec_keys(kExecs[0], seed);
      const UavRun resumed = run_uav(rkeys, dir.path(), &cps[0]);
      EXPECT_EQ(resumed.stats.fingerprint, whole.stats.fingerprint) << what;
      EXPECT_EQ(differing(files_of(dir.path()), files_of(whole_dir.path())), "") << what;
    }
  }
}

// ---- the file ----

Checkpoint sample() {
  Checkpoint cp;
  cp.time = 12.5;
  cp.actors = {{3, 7, {std::byte{1}, std::byte{2}}}, {0, 0, {}}};
  cp.fingerprint = {1, 2, 3, 4};
  cp.pending = {{EventKey{13.0, 1, 1, 9}, 0, 4, 0xabc, {std::byte{5}}}};
  cp.stats.events_committed = 99;
  cp.stats.per_lp = {{1, 2, 3, 4}};
  cp.stats.rollback_causes = {{"ping", 5, 6}};
  cp.model_outputs = {std::byte{9}, std::byte{8}};
  cp.message_log_bytes = 77;
  return cp;
}

CheckpointHeader sample_header() {
  CheckpointHeader h;
  h.format = kCheckpointFormat;
  h.version = uavwarp::kVersion;
  h.model = "phold";
  h.config_digest = 0x1234;
  h.sequence = 4;
  h.time = 12.5;
  h.end_time = 100;
  return h;
}

std::string error_of(const std::string& path) {
  try {
    (void)read_checkpoint(path);
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "";
}

TEST(CheckpointFile, RoundTripsAndRefusesDamageWithItsReason) {
  TempDir dir;
  const std::string path = (dir.path() / "c.uwc").string();
  write_checkpoint(path, sample_header(), sample());
  for (const auto& f : fs::directory_iterator(dir.path()))  // no temporary file left
    EXPECT_EQ(f.path().filename(), "c.uwc");
  const auto [h, cp] = read_checkpoint(path);
  EXPECT_EQ(h.model, "phold");
  EXPECT_EQ(h.sequence, 4u);
  EXPECT_EQ(h.config_digest, 0x1234u);
  EXPECT_EQ(read_checkpoint_header(path).time, 12.5);
  EXPECT_EQ(cp.time, 12.5);
  ASSERT_EQ(cp.actors.size(), 2u);
  EXPECT_EQ(cp.actors[0].send_seq, 3u);
  EXPECT_EQ(cp.actors[0].rng_counter, 7u);
  EXPECT_EQ(cp.actors[0].state.size(), 2u);
  EXPECT_EQ(cp.fingerprint, (std::vector<std::uint64_t>{1, 2, 3, 4}));
  ASSERT_EQ(cp.pending.size(), 1u);
  EXPECT_TRUE(cp.pending[0].key == (EventKey{13.0, 1, 1, 9}));
  EXPECT_EQ(cp.pending[0].digest, 0xabcu);
  EXPECT_EQ(cp.stats.events_committed, 99u);
  ASSERT_EQ(cp.stats.rollback_causes.size(), 1u);
  EXPECT_EQ(cp.stats.rollback_causes[0].type, "ping");
  EXPECT_EQ(cp.message_log_bytes, 77u);

  const std::string good = slurp(path);
  const auto damaged = [&](const std::string& bytes) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
    return error_of(path);
  };
  std::string flipped = good;
  flipped[flipped.size() - 3] ^= 0x40;
  EXPECT_NE(damaged(flipped).find("corrupt checkpoint (its checksum does not match)"),
            std::string::npos);
  for (std::size_t cut : {good.size() - 1, good.size() / 2, std::size_t{20}, std::size_t{4}}) {
    const std::string e = damaged(good.substr(0, cut));
    EXPECT_TRUE(e.find("truncated checkpoint") != std::string::npos ||
                e.find("not a uavwarp checkpoint") != std::string::npos)
        << cut << ": " << e;
    EXPECT_NE(e.find(path), std::string::npos) << e;
  }
  EXPECT_NE(damaged("model = \"phold\"\n").find("not a uavwarp checkpoint"), std::string::npos);
  EXPECT_NE(damaged("").find("not a uavwarp checkpoint"), std::string::npos);
  CheckpointHeader old = sample_header();
  old.version = "0.0.1";
  write_checkpoint(path, old, sample());
  EXPECT_NE(error_of(path).find("written by uavwarp 0.0.1, this is uavwarp"), std::string::npos);
  CheckpointHeader future = sample_header();
  future.format = kCheckpointFormat + 1;
  write_checkpoint(path, future, sample());
  EXPECT_NE(error_of(path).find("checkpoint format"), std::string::npos);
  fs::remove(path);
  EXPECT_NE(error_of(path).find("cannot open"), std::string::npos);
}

// A checkpoint of another configuration does not fit the model: refused, not run.
TEST(CheckpointFile, ACheckpointOfAnotherScenarioIsRefused) {
  TempDir a, b;
  const UavRun run_a = run_uav({"checkpoint.every=2000", "metrics.mnt=1000"}, a.path());
  ASSERT_FALSE(run_a.checkpoints.empty());
  Config config = small_config({"uav.count=5", "metrics.mnt=1000"});
  RunOptions o = read_run_options(config);
  auto made = uavwarp::models::make_model(config, o);
  config.check_unknown();
  o.resume = &run_a.checkpoints[0];
  EXPECT_THROW(uavwarp::run(*made, o), CheckpointError);
}

// ---- the CLI ----

using uwcli::Started;
using uwcli::wait_code;

Started start(const std::vector<std::string>& args, const fs::path& dir) {
  return uwcli::start_process(UAVWARP_BIN, args, dir);
}

int run_cli(const std::vector<std::string>& args, const fs::path& dir) {
  return wait_code(start(args, dir).pid);
}

// The paper scenario to its end (0.8 s sequentially in a release build), or to a quarter of it
// in a sanitizer build (~10x slower), where every resume runs the rest of it again.
std::string paper_end() {
  return std::getenv("UAVWARP_TEST_SEEDS") != nullptr ? "run.end_time=10000" : "run.end_time=40000";
}

std::vector<std::string> paper_run(const std::string& mode, unsigned threads, std::uint64_t seed,
                                   const fs::path& out, const std::string& every) {
  return {"run",
          std::string(UAVWARP_SOURCE_DIR) + "/configs/paper.toml",
          "--mode",
          mode,
          "--threads",
          std::to_string(threads),
          "--seed",
          std::to_string(seed),
          "--set",
          "metrics.mnt=1000",
          "--set",
          paper_end(),
          "--checkpoint-every",
          every,
          "--quiet",
          "--out",
          out.string()};
}

bool wait_for(const fs::path& f, int tenths_of_ms = 600000) {
  for (int i = 0; i < tenths_of_ms / 10; ++i) {
    if (fs::exists(f)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

// The paper scenario whole, once per seed (sequentially, without checkpoints): what every killed
// and resumed run must end as.
std::map<std::string, std::string> reference(std::uint64_t seed, const fs::path& dir) {
  const fs::path out = dir / ("ref" + std::to_string(seed));
  std::vector<std::string> args = paper_run("sequential", 1, seed, out, "0");
  EXPECT_EQ(run_cli(args, dir), 0) << slurp(dir / "stderr");
  return files_of(out);
}

bool same_run(const std::map<std::string, std::string>& a,
              const std::map<std::string, std::string>& b, std::string& why) {
  for (const auto& [f, text] : a) {
    if (f == "stats.json") continue;
    auto it = b.find(f);
    if (it == b.end()) {
      why = f + " missing";
      return false;
    }
    if (it->second != text) {
      why = f + " differs";
      return false;
    }
  }
  const auto fa = nlohmann::json::parse(a.at("stats.json"))["fingerprint"];
  const auto fb = nlohmann::json::parse(b.at("stats.json"))["fingerprint"];
  if (fa != fb) {
    why = "fingerprint " + fb.dump() + " against " + fa.dump();
    return false;
  }
  return true;
}

// SIGKILL at a random moment after the first checkpoint, in each mode at T = 1 and 2, then
// `uavwarp resume` in another mode: the files and the fingerprint of a run never stopped.
TEST(CheckpointCli, SigkillAtRandomMomentsThenResumeGivesTheWholeRun) {
  const bool sanitized = std::getenv("UAVWARP_TEST_SEEDS") != nullptr;
  const std::uint64_t seeds = sanitized ? 1 : 2;
  const std::vector<std::string> modes = {"sequential", "lockstep", "optimistic"};
  TempDir dir;
  std::mt19937_64 rng(20261221);
  unsigned resumed_mid_run = 0;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    const auto want = reference(seed, dir.path());
    for (std::size_t m = 0; m < modes.size(); ++m) {
      for (const unsigned threads : {1u, 2u}) {
        // Sanitized: the two runs with threads to share (optimistic T=2, lock-step T=1 resumed
        // by optimistic T=2); the release build runs all six.
        if (sanitized && (m == 0 || threads != (m == 2 ? 2u : 1u))) continue;
        const std::string what =
            modes[m] + " T=" + std::to_string(threads) + " seed " + std::to_string(seed);
        const fs::path out = dir.path() / ("kill-" + modes[m] + std::to_string(threads));
        fs::remove_all(out);
        const Started p = start(paper_run(modes[m], threads, seed, out, "2000"), dir.path());
        ASSERT_TRUE(wait_for(out / "checkpoints" / "checkpoint-000001.uwc")) << what;
        std::this_thread::sleep_for(std::chrono::milliseconds(rng() % (sanitized ? 1500 : 500)));
        ::kill(p.pid, SIGKILL);
        const int killed = wait_code(p.pid);
        resumed_mid_run += killed == 128 + SIGKILL;
        const std::string other = modes[(m + 1) % modes.size()];
        const int code = run_cli({"resume", out.string(), "--mode", other, "--threads",
                                  std::to_string(3 - threads), "--quiet"},
                                 dir.path());
        ASSERT_EQ(code, 0) << what << ": " << slurp(dir.path() / "stderr");
        // A temporary file the kill left (a checkpoint being written) is cleared by the resume.
        for (const fs::path& d : {out, out / "checkpoints"})
          for (const auto& f : fs::directory_iterator(d))
            EXPECT_EQ(f.path().filename().string().find(".tmp"), std::string::npos)
                << what << ": " << f.path();
        std::string why;
        EXPECT_TRUE(same_run(want, files_of(out), why)) << what << ": " << why;
        const auto stats = nlohmann::json::parse(slurp(out / "stats.json"));
        EXPECT_EQ(stats["status"], "complete") << what;
      }
    }
  }
  EXPECT_GT(resumed_mid_run, 0u) << "every run finished before its kill: nothing was tested";
}

// SIGINT with checkpoints on: exit 130, "status": "interrupted", a checkpoint where it stopped and
// the command that continues it on stderr; resumed, the whole run.
TEST(CheckpointCli, SigintInEveryModeLeavesAResumableRun) {
  TempDir dir;
  const auto want = reference(1, dir.path());
  // Sanitized builds (UAVWARP_TEST_SEEDS set, about ten times slower) take the optimistic mode
  // only: its workers' pause for the cut is the threaded part; the release build runs all three.
  const bool sanitized = std::getenv("UAVWARP_TEST_SEEDS") != nullptr;
  for (const std::string mode : {"sequential", "lockstep", "optimistic"}) {
    if (sanitized && mode != "optimistic") continue;
    const fs::path out = dir.path() / ("int-" + mode);
    const Started p = start(paper_run(mode, 2, 1, out, "100000"), dir.path());
    ASSERT_TRUE(wait_for(out / "utility.csv")) << mode;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    ::kill(p.pid, SIGINT);
    const int code = wait_code(p.pid);
    if (code == 0) continue;  // it finished first (a slow start): nothing to resume
    ASSERT_EQ(code, 130) << mode << ": " << slurp(dir.path() / "stderr");
    const std::string err = slurp(dir.path() / "stderr");
    EXPECT_NE(err.find("checkpoint written to"), std::string::npos) << mode << ": " << err;
    EXPECT_NE(err.find("continue with: uavwarp resume"), std::string::npos) << mode << ": " << err;
    const auto stats = nlohmann::json::parse(slurp(out / "stats.json"));
    EXPECT_EQ(stats["status"], "interrupted") << mode;
    EXPECT_TRUE(fs::exists(out / "checkpoints" / "checkpoint-000001.uwc")) << mode;
    EXPECT_EQ(run_cli({"validate", out.string()}, dir.path()), 1) << mode;
    EXPECT_NE(slurp(dir.path() / "stdout").find("an interrupted run"), std::string::npos) << mode;
    EXPECT_EQ(run_cli({"resume", (out / "checkpoints").string(), "--quiet"}, dir.path()), 0)
        << mode << ": " << slurp(dir.path() / "stderr");
    std::string why;
    EXPECT_TRUE(same_run(want, files_of(out), why)) << mode << ": " << why;
    EXPECT_EQ(run_cli({"validate", out.string()}, dir.path()), 0) << mode;
    EXPECT_NE(slurp(dir.path() / "stdout").find("a complete run"), std::string::npos) << mode;
  }
}

// A second Ctrl-C exits at once, wherever the first had got to: the files are still consistent
// with the last checkpoint, and the run resumes from it to the whole run.
TEST(CheckpointCli, ASecondSigintLeavesTheLastCheckpointResumable) {
  TempDir dir;
  const auto want = reference(1, dir.path());
  const fs::path out = dir.path() / "twice";
  const Started p = start(paper_run("optimistic", 2, 1, out, "2000"), dir.path());
  ASSERT_TRUE(wait_for(out / "checkpoints" / "checkpoint-000002.uwc"));
  ::kill(p.pid, SIGINT);
  ::kill(p.pid, SIGINT);
  const int code = wait_code(p.pid);
  if (code == 0) GTEST_SKIP() << "the run finished before the signals";
  EXPECT_EQ(code, 130);
  EXPECT_EQ(run_cli({"resume", out.string(), "--quiet"}, dir.path()), 0)
      << slurp(dir.path() / "stderr");
  std::string why;
  EXPECT_TRUE(same_run(want, files_of(out), why)) << why;
}

// Damaged, truncated, foreign-version and other-run checkpoints: exit 2 with the reason, and the
// output files left as they were. A newest one damaged with an older good one beside it: a
// warning, and the older one resumed.
TEST(CheckpointCli, BadCheckpointsAreRefusedWithExitTwo) {
  TempDir dir;
  const fs::path base = dir.path() / "base";
  ASSERT_EQ(
      run_cli({"run", std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml", "--set",
               "metrics.mnt=1000", "--checkpoint-every", "1000", "--quiet", "--out", base.string()},
              dir.path()),
      0);
  const auto want = files_of(base);
  const fs::path other = dir.path() / "other";  // another run: another seed
  ASSERT_EQ(run_cli({"run", std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml", "--set",
                     "metrics.mnt=1000", "--seed", "9", "--checkpoint-every", "1000", "--quiet",
                     "--out", other.string()},
                    dir.path()),
            0);
  const auto checkpoints = [](const fs::path& out) {
    std::vector<fs::path> v;
    for (const auto& f : fs::directory_iterator(out / "checkpoints"))
      if (f.path().extension() == ".uwc") v.push_back(f.path());
    std::sort(v.begin(), v.end());
    return v;
  };
  ASSERT_EQ(checkpoints(base).size(), 3u);  // checkpoint.keep = 3 by default

  struct Case {
    const char* name;
    std::function<void(const fs::path& ckpt)> damage;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"corrupt",
       [](const fs::path& c) {
         std::string s = slurp(c);
         s[s.size() / 2] ^= 0x10;
         std::ofstream(c, std::ios::binary | std::ios::trunc) << s;
       },
       "corrupt checkpoint"},
      {"truncated", [](const fs::path& c) { fs::resize_file(c, fs::file_size(c) * 2 / 3); },
       "truncated checkpoint"},
      {"foreign version",
       [](const fs::path& c) {
         auto [h, cp] = read_checkpoint(c.string());
         h.version = "0.0.1";
         write_checkpoint(c.string(), h, cp);
       },
       "written by uavwarp 0.0.1"},
      {"another run",
       [&](const fs::path& c) {
         fs::copy_file(checkpoints(other).back(), c, fs::copy_options::overwrite_existing);
       },
       "taken by a run of another configuration"},
  };
  for (const Case& k : cases) {
    const fs::path out = dir.path() / (std::string("case-") + k.name);
    fs::copy(base, out, fs::copy_options::recursive);
    // The run.json names the output directory: this copy's.
    auto manifest = nlohmann::json::parse(slurp(out / "checkpoints" / "run.json"));
    manifest["out_dir"] = out.string();
    std::ofstream(out / "checkpoints" / "run.json", std::ios::trunc) << manifest.dump(2);
    const auto cps = checkpoints(out);
    for (std::size_t i = 0; i + 1 < cps.size(); ++i) fs::remove(cps[i]);  // the newest only
    k.damage(cps.back());
    const auto before = files_of(out);
    EXPECT_EQ(run_cli({"resume", out.string(), "--quiet"}, dir.path()), 2) << k.name;
    const std::string err = slurp(dir.path() / "stderr");
    EXPECT_NE(err.find(k.message), std::string::npos) << k.name << ": " << err;
    EXPECT_NE(err.find(cps.back().filename().string()), std::string::npos) << k.name << ": " << err;
    EXPECT_EQ(files_of(out), before) << k.name << ": a refused resume changed the files";
  }
  // The newest damaged, an older one good: resumed from that one, with a warning.
  const fs::path out = dir.path() / "fallback";
  fs::copy(base, out, fs::copy_options::recursive);
  auto manifest = nlohmann::json::parse(slurp(out / "checkpoints" / "run.json"));
  manifest["out_dir"] = out.string();
  std::ofstream(out / "checkpoints" / "run.json", std::ios::trunc) << manifest.dump(2);
  const auto cps = checkpoints(out);
  fs::resize_file(cps.back(), 100);
  EXPECT_EQ(run_cli({"resume", out.string(), "--quiet"}, dir.path()), 0)
      << slurp(dir.path() / "stderr");
  EXPECT_NE(slurp(dir.path() / "stderr").find("warning"), std::string::npos);
  std::string why;
  EXPECT_TRUE(same_run(want, files_of(out), why)) << why;
  // A manifest that is not one, and a directory without checkpoints.
  std::ofstream(out / "checkpoints" / "run.json", std::ios::trunc) << "{ not json";
  EXPECT_EQ(run_cli({"resume", out.string()}, dir.path()), 2);
  EXPECT_NE(slurp(dir.path() / "stderr").find("run.json"), std::string::npos);
  EXPECT_EQ(run_cli({"resume", dir.path().string()}, dir.path()), 2);
  EXPECT_NE(slurp(dir.path() / "stderr").find("not a checkpoint directory"), std::string::npos);
}

// A fresh run refuses a checkpoint directory that holds another run's checkpoints, or this run's
// (resume those), before it creates anything; checkpoints need somewhere to go.
TEST(CheckpointCli, AFreshRunDoesNotOverwriteCheckpoints) {
  TempDir dir;
  const std::string config = std::string(UAVWARP_SOURCE_DIR) + "/configs/small.toml";
  const fs::path ckpt = dir.path() / "ck";
  const auto args = [&](const std::string& seed, const fs::path& out) {
    return std::vector<std::string>{"run",
                                    config,
                                    "--set",
                                    "metrics.mnt=1000",
                                    "--seed",
                                    seed,
                                    "--checkpoint-every",
                                    "1000",
                                    "--checkpoint-dir",
                                    ckpt.string(),
                                    "--quiet",
                                    "--out",
                                    out.string()};
  };
  ASSERT_EQ(run_cli(args("1", dir.path() / "a"), dir.path()), 0);
  EXPECT_EQ(run_cli(args("1", dir.path() / "b"), dir.path()), 2);
  EXPECT_NE(slurp(dir.path() / "stderr").find("holds checkpoints of this run already"),
            std::string::npos);
  EXPECT_EQ(run_cli(args("2", dir.path() / "c"), dir.path()), 2);
  EXPECT_NE(slurp(dir.path() / "stderr").find("holds the checkpoints of another run"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir.path() / "b"));
  EXPECT_FALSE(fs::exists(dir.path() / "c"));
  EXPECT_EQ(run_cli({"run", config, "--checkpoint-every", "1000", "--quiet"}, dir.path()), 2);
  EXPECT_NE(slurp(dir.path() / "stderr").find("needs --checkpoint-dir"), std::string::npos);
  // A directory whose name reads as a number is still a directory (the child runs in dir).
  const fs::path here = fs::current_path();
  fs::current_path(dir.path());
  const int numbered = run_cli({"run", config, "--set", "metrics.mnt=1000", "--checkpoint-every",
                                "1000", "--checkpoint-dir", "2026", "--quiet"},
                               dir.path());
  fs::current_path(here);
  EXPECT_EQ(numbered, 0) << slurp(dir.path() / "stderr");
  EXPECT_TRUE(fs::exists(dir.path() / "2026" / "run.json"));
}

}  // namespace
}  // namespace uwtest
