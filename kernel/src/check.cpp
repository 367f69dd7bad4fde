#include "uavwarp/check.hpp"

#include <algorithm>
#include <cstdio>
#include <vector>

#include "uavwarp/digest.hpp"

namespace uavwarp {
namespace {

std::string describe_message(const CommittedMessage& m, const std::string& type_name) {
  char b[200];
  std::snprintf(b, sizeof b, "time %.17g, from actor %u (its send #%llu) to actor %u, type %s",
                m.key.time, m.key.src, static_cast<unsigned long long>(m.key.seq), m.dst,
                type_name.c_str());
  return b;
}

}  // namespace

DeterminismReport check_determinism(const std::function<std::unique_ptr<Model>()>& make,
                                    RunOptions options) {
  DeterminismReport r;
  options.progress = false;
  options.profile_path.clear();
  options.message_log_path.clear();

  std::vector<CommittedMessage> reference;
  {
    RunOptions o = options;
    o.mode = Mode::sequential;
    o.threads = 1;
    o.lps = 1;
    o.on_committed_message = [&](const CommittedMessage& m) { reference.push_back(m); };
    auto model = make();
    r.sequential = run(*model, o);
  }
  r.messages = reference.size();

  std::size_t at = 0;
  std::unique_ptr<Model> model = make();
  const auto differs = [&](const CommittedMessage& seq,
                           const CommittedMessage& opt) -> std::string {
    if (opt.type != seq.type) return "the optimistic run committed another type of message here";
    if (opt.dst != seq.dst) return "the optimistic run sent it to another actor";
    if (opt.digest != seq.digest) return "its payload differs between the runs";
    return {};
  };
  {
    RunOptions o = options;
    o.mode = Mode::optimistic;
    o.threads = std::max(2u, options.threads);
    o.lps = 0xFFFFFFu;  // one LP per actor (capped at the actor count): rollbacks of single actors
    o.window = 0.0;     // unbounded optimism: stragglers are frequent
    o.adaptive_window = false;
    o.on_committed_message = [&](const CommittedMessage& m) {
      if (r.first) return;
      if (at < reference.size() && reference[at].key == m.key) {
        if (const std::string why = differs(reference[at], m); !why.empty())
          r.first = Divergence{reference[at], model->message_name(m.type), why};
        ++at;
        return;
      }
      // Keys differ: the smaller is the message only one run committed.
      if (at < reference.size() && reference[at].key < m.key)
        r.first = Divergence{reference[at], model->message_name(reference[at].type),
                             "only the sequential run committed it"};
      else
        r.first =
            Divergence{m, model->message_name(m.type), "only the optimistic run committed it"};
    };
    r.optimistic = run(*model, o);
  }
  if (!r.first && at < reference.size())
    r.first = Divergence{reference[at], model->message_name(reference[at].type),
                         "only the sequential run committed it"};
  r.rollbacks = r.optimistic.rollbacks;
  r.fingerprints_agree = r.sequential.fingerprint == r.optimistic.fingerprint;
  return r;
}

std::string DeterminismReport::describe() const {
  std::string o;
  char b[240];
  std::snprintf(b, sizeof b,
                "determinism check: %llu committed messages, sequential against optimistic "
                "(%u threads, %u LPs, %llu rollbacks)\n",
                static_cast<unsigned long long>(messages), optimistic.threads, optimistic.lps,
                static_cast<unsigned long long>(rollbacks));
  o += b;
  if (first) {
    o += "  DIVERGED at the first message that differs: " +
         describe_message(first->message, first->type_name) + ": " + first->what + ".\n";
    std::snprintf(b, sizeof b,
                  "  Look at actor %u's handler: what it sent depends on something rollback "
                  "does not restore (a member or global outside its state, the wall clock, an "
                  "unordered container).\n",
                  first->message.key.src);
    o += b;
  } else if (!fingerprints_agree) {
    o += "  DIVERGED: every committed message agrees, but the fingerprints do not (" +
         to_hex(sequential.fingerprint) + " against " + to_hex(optimistic.fingerprint) +
         "): an actor's final state or the model's finish() digest differs.\n";
  } else {
    o += "  passed: every committed message and the fingerprint " + to_hex(sequential.fingerprint) +
         " agree.\n";
  }
  if (rollbacks == 0)
    o += "  warning: the optimistic run never rolled back, so rollback was not tested (a longer "
         "run, or more actors, gives it stragglers).\n";
  return o;
}

}  // namespace uavwarp
