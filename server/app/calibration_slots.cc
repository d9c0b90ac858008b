#include "app/calibration_slots.h"

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "core/file_util.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// An empty id: none.
bool ValidSlotId(const std::string& id) { return id.empty() || IsPlainName(id); }

constexpr const char* kSourceSlot = "source";  // the folder of the source's own calibration

}  // namespace

std::string CalibrationSlotStore::SlotDir(const std::string& id) const {
  return (fs::path(slots_dir()) / (id.empty() ? kSourceSlot : "slot-" + id)).string();
}

Result<CalibrationSlotStore> CalibrationSlotStore::Open(const std::string& file) {
  CalibrationSlotStore store(file);
  const std::string state = (fs::path(store.slots_dir()) / "state.json").string();
  std::error_code ec;
  if (fs::exists(state, ec)) {
    Result<std::string> text = ReadFileToString(state);
    if (!text.ok()) return text.status();
    try {
      const json j = json::parse(*text);
      store.in_use_ = j.at("in_use").get<std::string>();
      if (j.contains("previous") && j["previous"].is_string()) store.previous_ = j["previous"].get<std::string>();
    } catch (const std::exception& e) {
      return Status::Invalid(StrCat(state, ": not a calibration state (", e.what(), ")"));
    }
    if (!ValidSlotId(store.in_use_) || (store.previous_ && !ValidSlotId(*store.previous_))) {
      return Status::Invalid(StrCat(state, ": bad slot id"));
    }
    Result<std::optional<Rig>> rig = store.InUseRig();
    if (!rig.ok()) return rig.status();
    TTV_RETURN_IF_ERROR(store.SyncFile(*rig));  // a crash between the commit and the copy
    store.RemoveStale();
    return store;
  }
  if (fs::exists(file, ec)) {
    // A calibration file from before the slots (or put there by hand): it is the one in use.
    Result<std::string> text = ReadFileToString(file);
    if (!text.ok()) return text.status();
    Result<Rig> rig = ParseRig(*text, file);
    if (!rig.ok()) return rig.status();
    Result<std::string> id = ReadFileToString(file + ".id");
    const std::string slot = id.ok() && ValidSlotId(*id) && !id->empty() ? *id : "imported";
    std::optional<std::string> report;
    if (Result<std::string> r = ReadFileToString(file + ".report.json"); r.ok()) report = *r;
    TTV_RETURN_IF_ERROR(store.Apply(slot, *text, report.value_or("")));
    store.previous_.reset();
    TTV_RETURN_IF_ERROR(store.WriteState(store.in_use_, std::nullopt));
  }
  return store;
}

Result<std::optional<Rig>> CalibrationSlotStore::SlotRig(const std::string& id) const {
  if (id.empty()) return std::optional<Rig>();
  const std::string path = (fs::path(SlotDir(id)) / "rig.yaml").string();
  Result<Rig> rig = ReadRig(path);
  if (!rig.ok()) return rig.status();
  return std::optional<Rig>(std::move(rig).value());
}

Result<std::optional<Rig>> CalibrationSlotStore::InUseRig() const { return SlotRig(in_use_); }

Result<std::optional<std::string>> CalibrationSlotStore::Report(const std::string& id) const {
  const std::string path = (fs::path(SlotDir(id)) / "report.json").string();
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::optional<std::string>();
  Result<std::string> text = ReadFileToString(path);
  if (!text.ok()) return text.status();
  return std::optional<std::string>(*text);
}

Status CalibrationSlotStore::WriteState(const std::string& in_use, const std::optional<std::string>& previous) {
  json j = {{"in_use", in_use}, {"previous", previous ? json(*previous) : json(nullptr)}};
  // WriteFileAtomically: a temporary file, fsync, one rename.
  TTV_RETURN_IF_ERROR(WriteFileAtomically((fs::path(slots_dir()) / "state.json").string(), j.dump(2) + "\n"));
  in_use_ = in_use;
  previous_ = previous;
  return Status::Ok();
}

Status CalibrationSlotStore::SyncFile(const std::optional<Rig>& rig) const {
  std::error_code ec;
  if (!rig) {
    fs::remove(file_, ec);
    return ec ? Status::Internal(StrCat(file_, ": ", ec.message())) : Status::Ok();
  }
  const std::string source = (fs::path(SlotDir(in_use_)) / "rig.yaml").string();
  Result<std::string> text = ReadFileToString(source);
  if (!text.ok()) return text.status();
  Result<std::string> now = ReadFileToString(file_);
  if (now.ok() && *now == *text) return Status::Ok();
  return WriteFileAtomically(file_, *text);
}

void CalibrationSlotStore::RemoveStale() const {
  std::error_code ec;
  const std::string keep_a = SlotDir(in_use_);
  const std::string keep_b = previous_ ? SlotDir(*previous_) : keep_a;
  for (const auto& entry : fs::directory_iterator(slots_dir(), ec)) {
    if (!entry.is_directory(ec)) continue;
    const std::string path = entry.path().string();
    if (path != keep_a && path != keep_b) fs::remove_all(entry.path(), ec);
  }
}

Status CalibrationSlotStore::Apply(const std::string& id, const std::string& rig_yaml, const std::string& report_json) {
  if (id.empty() || !ValidSlotId(id)) return Status::BadField("id", StrCat("bad calibration id \"", id, "\""));
  Result<Rig> rig = ParseRig(rig_yaml, id + "/rig.yaml");
  if (!rig.ok()) return rig.status();
  std::error_code ec;
  fs::create_directories(slots_dir(), ec);
  if (ec) return Status::Internal(StrCat(slots_dir(), ": ", ec.message()));
  // The slot's folder, complete before it gets its name.
  const std::string dir = SlotDir(id);
  const std::string tmp = dir + ".tmp";
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (ec) return Status::Internal(StrCat(tmp, ": ", ec.message()));
  TTV_RETURN_IF_ERROR(WriteFileAtomically((fs::path(tmp) / "rig.yaml").string(), rig_yaml));
  if (!report_json.empty()) TTV_RETURN_IF_ERROR(WriteFileAtomically((fs::path(tmp) / "report.json").string(), report_json));
  if (dir == SlotDir(in_use_) || (previous_ && dir == SlotDir(*previous_))) {
    return Status(StatusCode::kFailedPrecondition, StrCat("calibration ", id, " is already applied"));
  }
  fs::remove_all(dir, ec);
  fs::rename(tmp, dir, ec);
  if (ec) return Status::Internal(StrCat("cannot rename ", tmp, " to ", dir, ": ", ec.message()));
  if (in_use_.empty()) fs::create_directories(SlotDir(""), ec);  // the source's own, as a folder
  // The commit.
  TTV_RETURN_IF_ERROR(WriteState(id, in_use_));
  TTV_RETURN_IF_ERROR(SyncFile(std::move(rig).value()));
  RemoveStale();
  return Status::Ok();
}

Result<std::optional<Rig>> CalibrationSlotStore::Rollback() {
  if (!previous_) return Status(StatusCode::kFailedPrecondition, "no previous calibration to roll back to");
  const std::string target = *previous_;
  Result<std::optional<Rig>> rig = SlotRig(target);
  if (!rig.ok()) return rig.status().WithPrefix("the previous calibration");
  const std::string replaced = in_use_;
  TTV_RETURN_IF_ERROR(WriteState(target, replaced));
  const Status synced = SyncFile(*rig);
  if (!synced.ok()) return synced.WithPrefix(StrCat("rolled back, but ", file_, " is stale"));
  return rig;
}

}  // namespace ttv
