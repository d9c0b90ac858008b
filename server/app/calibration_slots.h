// The calibrations a server has applied, on disk, crash-safe. The one in use and the one before
// it are slots: one folder each under `FILE.slots/` (rig.yaml, report.json; the source's own
// calibration is the slot with no rig.yaml, id ""), and `FILE.slots/state.json` names the two.
// Applying writes the new slot's folder (under a temporary name, renamed when complete), then
// state.json by one atomic rename: that rename is the commit, so a crash at any instant leaves
// either the old or the new state. `FILE` itself (the rig in use, what `ttvision serve` reads at
// start) is a copy brought up to date after each commit and repaired by Open.
#pragma once

#include <optional>
#include <string>

#include "core/rig.h"
#include "core/status.h"

namespace ttv {

class CalibrationSlotStore {
 public:
  // Reads the state (none yet: FILE, if it exists, becomes the slot in use, id "imported"), and
  // makes FILE match the slot in use. Errors name the file and the problem.
  static Result<CalibrationSlotStore> Open(const std::string& file);

  const std::string& file() const { return file_; }
  std::string slots_dir() const { return file_ + ".slots"; }
  // The slot in use ("": the source's own) and the previous one (nullopt: none).
  const std::string& in_use() const { return in_use_; }
  const std::optional<std::string>& previous() const { return previous_; }
  // The rig of the slot in use (nullopt: the source's own).
  Result<std::optional<Rig>> InUseRig() const;
  Result<std::optional<std::string>> Report(const std::string& id) const;

  // Commits a new slot `id` (letters, digits, '-', '_') as in use; the one in use becomes the
  // previous one. On error the state is as before.
  Status Apply(const std::string& id, const std::string& rig_yaml, const std::string& report_json);
  // Swaps the slot in use and the previous one (a second rollback undoes the first) and returns
  // the rig now in use. kFailedPrecondition when there is no previous one; a previous slot that
  // cannot be read is an error naming its file, and the state is left as it was.
  Result<std::optional<Rig>> Rollback();

 private:
  explicit CalibrationSlotStore(std::string file) : file_(std::move(file)) {}
  std::string SlotDir(const std::string& id) const;
  Result<std::optional<Rig>> SlotRig(const std::string& id) const;
  Status WriteState(const std::string& in_use, const std::optional<std::string>& previous);
  Status SyncFile(const std::optional<Rig>& rig) const;
  void RemoveStale() const;

  std::string file_;
  std::string in_use_;
  std::optional<std::string> previous_;
};

}  // namespace ttv
