#pragma once
// In-flight snapshots of a sweep's running batches (docs/reliability.md): DIR/snapshots/
// learners-<first>-<count>.snap, one per batch of learners, each written atomically (temporary
// file, fsync, rename) while the batch runs. A file holds its sweep's config hash, the learners it
// covers and the batch state (core/batch_io.hpp). `--resume` loads the file of a batch when it
// starts, so its learners continue mid-run; a file of another configuration, of another batch
// split, or a damaged or truncated one is refused by name, never silently used. A file is deleted
// once results.csv holds every one of its learners.
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "hybridlearn/core/batch.hpp"

namespace hybridlearn {

class SnapshotStore {
 public:
  // Reads the names of the snapshots in `dir` (created on the first save) and deletes the
  // temporary files of writes a kill cut short.
  SnapshotStore(std::string dir, std::string config_hash);
  const std::string& dir() const noexcept { return dir_; }
  // Writes the standing batch of `learners` (thread-safe).
  void save(const std::vector<int>& learners, const LearnerBatch& batch);
  // Loads the snapshot of exactly `learners` into `batch` and returns true; false when there is
  // none. Throws ValidationError naming the file when it cannot be used.
  bool restore(const std::vector<int>& learners, LearnerBatch& batch);
  // Deletes the snapshots whose learners are all done (results.csv holds them).
  void prune(const std::function<bool(int learner)>& done);
  // Reads the names of the snapshots in dir again, leaving temporary files alone: for a store
  // that prunes what other processes save (MPI rank 0; their writes may be in flight).
  void rescan();
  long saves() const;
  std::size_t bytes_last() const;  // size of the last file written

 private:
  std::string path_of(const std::vector<int>& learners) const;
  std::string dir_, hash_;
  mutable std::mutex mutex_;
  std::map<std::string, std::vector<int>> files_;  // path -> its learners
  long saves_ = 0;
  std::size_t bytes_last_ = 0;
};

}  // namespace hybridlearn
