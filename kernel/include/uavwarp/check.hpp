// A determinism check for model authors, after ROSS's rollback-check mode: run the model
// sequentially, then optimistically with rollbacks provoked, and compare every committed message
// (key, receiver, type, payload digest) and the final fingerprint. A model that keeps something
// outside its actors' state (a member counter, a global, a cache), reads the wall clock or
// iterates an unordered container gives itself away at the first message that differs, whose
// sender is where to look.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "uavwarp/model.hpp"
#include "uavwarp/run.hpp"

namespace uavwarp {

struct Divergence {
  // The earliest committed message on which the runs differ, as the sequential run has it (or,
  // when only the optimistic run committed it, as that one has it).
  CommittedMessage message;
  std::string type_name;  // Model::message_name(message.type)
  std::string what;  // what differs: the payload, the receiver, the type, or which run lacks it
};

struct DeterminismReport {
  std::optional<Divergence> first;  // none: every committed message agreed
  bool fingerprints_agree =
      false;                    // the kernel's fingerprint, the model's finish() digest included
  std::uint64_t messages = 0;   // committed messages of the sequential run
  std::uint64_t rollbacks = 0;  // in the optimistic run: 0 means the check proved little
  RunStats sequential, optimistic;
  bool passed() const { return !first && fingerprints_agree; }
  // A paragraph for a terminal: the verdict, the first divergence and its sender.
  std::string describe() const;
};

// Builds a fresh model with make() for each run. options gives the end time, seed and model
// settings; the check sets the mode, threads (at least 2), LPs (one per actor) and an unbounded
// optimism window for the optimistic run, so that stragglers and rollbacks are frequent.
DeterminismReport check_determinism(const std::function<std::unique_ptr<Model>()>& make,
                                    RunOptions options);

}  // namespace uavwarp
