// The constants of the kernel's machinery, in one place. Each default is what measured best on
// the development machine (bench/README.md); a run's results never depend on them, only its
// speed. Set them for experiments under [kernel.tuning] (or --set kernel.tuning.NAME=VALUE);
// every key is validated like any other. The GVT interval is kernel.gvt_interval.
#pragma once

namespace uavwarp {

struct Tuning {
  // Events a worker runs between two looks at its inbox and at GVT: each look reads other cores'
  // lines, and a message noticed a few events later only risks a little more rollback.
  unsigned burst = 8;
  // Messages to one worker that go out as one batch: 32 pointers fill four ring slot lines, and
  // each publication moves two lines between the cores.
  unsigned batch = 32;
  // Events after which a worker sends whatever waits in its outboxes, so that a sparse
  // destination's messages do not wait long (late, they arrive as stragglers).
  unsigned flush_every = 256;
  // Events between two publications of where a worker is (the adaptive lead's input), a power of
  // two: each is a cache-line transfer, and every 32 events cost a few percent of a PHOLD event.
  unsigned hint_every = 256;
  // Across processes: drains between two probes of MPI by a busy worker, a power of two (a
  // waiting worker probes at every drain). A probe costs about a PHOLD event; 4, 16 and 64 ran
  // PHOLD at 2 processes x 1 worker alike on the development machine.
  unsigned probe_every = 4;
  // Slots of each ring between two workers, a power of two; what a full ring cannot take waits
  // in the sender's outbox.
  unsigned ring_slots = 4096;
  // Idle calls a waiting optimistic worker spins before it yields, when every worker has a core
  // (with more workers than cores it yields after 64): a yield is a system call, slow under a
  // hypervisor, and the UAV model's workers wait tens of microseconds at every half slice.
  unsigned spin = 4096;
  // Pause spins at lock-step's barrier before a worker sleeps, when every worker has a core (64
  // otherwise): std::barrier's early sleep cost lock-step 15% on paper.toml.
  unsigned barrier_spin = 16384;
  // The adaptive lead over the slowest worker, in units of GVT progress per gvt_interval events:
  // multiplied by lead_decrease while more than 1% of the work rolls back, else grown by
  // lead_increase, within [lead_min, lead_max]. Gentler steps let a descheduled worker's peer
  // run far ahead and roll back a third of its work (PHOLD at 2 threads on a shared core).
  double lead_decrease = 0.5;
  double lead_increase = 0.125;
  double lead_min = 0.25;
  double lead_max = 64.0;
  // GVT rounds over which the load balancer compares how long each worker waited, and the share
  // of that wall time by which two must differ (twice in a row) before an LP moves: less and an
  // LP moves back and forth with the noise of a shared machine.
  unsigned balance_rounds = 64;
  double balance_threshold = 0.1;
  // Across processes (RunOptions::rank_balance_every): the share of the slowest process's time
  // that new bounds between the processes' blocks of LPs must save before LPs move; less and LPs
  // move back and forth with the noise of the measurement.
  double rank_balance_gain = 0.03;
  // Tests: at every segment end, this many LPs cross one bound between two processes' blocks
  // whatever the speeds (the bound and the direction change from one segment end to the next).
  unsigned rank_forced_moves = 0;
};

}  // namespace uavwarp
