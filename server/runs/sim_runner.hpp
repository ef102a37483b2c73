#pragma once
// SimRunner: one queued run on the simulator, on the calling worker thread. It drives
// core::Experiment in chunks: `fast` runs chunk after chunk, `realtime` runs are paced to the
// wall clock (chunks of ~1/30 s of samples, then sleep_until the next deadline). Between chunks,
// and only there, it applies live gain changes and a stop request; it never waits for a reader
// or for the database (events go to the writer; the result is stored after the loop, in one
// transaction, with its traces).
#include <cstddef>

#include "runs/live_run.hpp"
#include "runs/run_writer.hpp"

namespace pealab::runs {

class SimRunner {
 public:
  struct Options {
    std::size_t fast_chunk = 4096;         ///< steps per chunk of a fast run (granularity of stop/tuning)
    double realtime_chunk_s = 1.0 / 30.0;  ///< wall time per chunk of a realtime run
  };
  SimRunner(RunWriter& writer, Options options) : writer_(writer), options_(options) {}

  /// Builds the run's experiment, runs it to its end (or a stop) and stores the result; a run
  /// that cannot be built or started is stored `failed` with the reason.
  void execute(LiveRun& run);

 private:
  void apply_pending(LiveRun& run, Experiment& exp);

  RunWriter& writer_;
  const Options options_;
};

}  // namespace pealab::runs
