#include "app/calibration_slots.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/file_util.h"
#include "core/test_temp_dir.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;

std::string RigText(double fx) {
  Result<Rig> read = ReadRig("tests/fixtures/rig/two_cameras.yaml");
  EXPECT_TRUE(read.ok()) << read.status().ToString();
  Rig rig = *read;
  for (RigCamera& c : rig.cameras) c.model.fx = fx;
  return FormatRig(rig);
}

double FocalOf(const std::optional<Rig>& rig) { return rig ? rig->cameras[0].model.fx : 0.0; }

TEST(CalibrationSlots, ApplyRollbackAndRollbackAgain) {
  const std::string file = (fs::path(testing::ProcessTempDir("slots")) / "calib" / "rig.yaml").string();
  Result<CalibrationSlotStore> store = CalibrationSlotStore::Open(file);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  EXPECT_EQ(store->in_use(), "");
  EXPECT_FALSE(store->previous());
  EXPECT_FALSE(store->Rollback().ok());  // nothing to roll back to

  ASSERT_TRUE(store->Apply("cal-a", RigText(1000), "{\"rms_px\": 0.1}").ok());
  EXPECT_EQ(store->in_use(), "cal-a");
  EXPECT_EQ(store->previous(), std::optional<std::string>(""));
  ASSERT_TRUE(fs::exists(file));
  EXPECT_EQ(FocalOf(*ReadRig(file)), 1000);
  ASSERT_TRUE(store->Apply("cal-b", RigText(1100), "").ok());
  EXPECT_EQ(FocalOf(*ReadRig(file)), 1100);
  EXPECT_EQ(store->previous(), std::optional<std::string>("cal-a"));
  // Only the two slots are kept.
  EXPECT_FALSE(fs::exists(fs::path(store->slots_dir()) / "source"));

  Result<std::optional<Rig>> back = store->Rollback();
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(FocalOf(*back), 1000);
  EXPECT_EQ(FocalOf(*ReadRig(file)), 1000);
  EXPECT_EQ(store->in_use(), "cal-a");
  Result<std::optional<Rig>> again = store->Rollback();  // undoes the first
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(FocalOf(*again), 1100);

  // A new store over the same folder sees the same state.
  Result<CalibrationSlotStore> reopened = CalibrationSlotStore::Open(file);
  ASSERT_TRUE(reopened.ok()) << reopened.status().ToString();
  EXPECT_EQ(reopened->in_use(), "cal-b");
  EXPECT_EQ(reopened->previous(), std::optional<std::string>("cal-a"));
}

TEST(CalibrationSlots, RollingBackToTheSourcesOwnRemovesTheFile) {
  const std::string file = (fs::path(testing::ProcessTempDir("slots-source")) / "rig.yaml").string();
  Result<CalibrationSlotStore> store = CalibrationSlotStore::Open(file);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->Apply("cal-a", RigText(1000), "").ok());
  Result<std::optional<Rig>> back = store->Rollback();
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_FALSE(back->has_value());
  EXPECT_FALSE(fs::exists(file));
  EXPECT_EQ(store->in_use(), "");
}

TEST(CalibrationSlots, OpenRepairsTheFileAfterACrashBetweenCommitAndCopy) {
  const std::string file = (fs::path(testing::ProcessTempDir("slots-crash")) / "rig.yaml").string();
  {
    Result<CalibrationSlotStore> store = CalibrationSlotStore::Open(file);
    ASSERT_TRUE(store.ok());
    ASSERT_TRUE(store->Apply("cal-a", RigText(1000), "").ok());
    ASSERT_TRUE(store->Apply("cal-b", RigText(1100), "").ok());
  }
  // As if the server died after state.json's rename, before the copy: the file is the old one.
  ASSERT_TRUE(WriteFileAtomically(file, RigText(1000)).ok());
  // And a half-written slot folder from an apply that never committed.
  fs::create_directories(fs::path(file + ".slots") / "slot-cal-c.tmp");
  Result<CalibrationSlotStore> store = CalibrationSlotStore::Open(file);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  EXPECT_EQ(store->in_use(), "cal-b");
  EXPECT_EQ(FocalOf(*ReadRig(file)), 1100);
  EXPECT_FALSE(fs::exists(fs::path(file + ".slots") / "slot-cal-c.tmp"));
}

TEST(CalibrationSlots, AnUnreadablePreviousSlotIsReportedAndNothingChanges) {
  const std::string file = (fs::path(testing::ProcessTempDir("slots-bad")) / "rig.yaml").string();
  Result<CalibrationSlotStore> store = CalibrationSlotStore::Open(file);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->Apply("cal-a", RigText(1000), "").ok());
  ASSERT_TRUE(store->Apply("cal-b", RigText(1100), "").ok());
  ASSERT_TRUE(WriteFileAtomically(file + ".slots/slot-cal-a/rig.yaml", "not: [a rig").ok());
  Result<std::optional<Rig>> back = store->Rollback();
  ASSERT_FALSE(back.ok());
  EXPECT_NE(back.status().message().find("previous calibration"), std::string::npos) << back.status().ToString();
  EXPECT_EQ(store->in_use(), "cal-b");
  EXPECT_EQ(FocalOf(*ReadRig(file)), 1100);
}

TEST(CalibrationSlots, AFileFromBeforeTheSlotsBecomesTheOneInUse) {
  const std::string file = (fs::path(testing::ProcessTempDir("slots-import")) / "rig.yaml").string();
  ASSERT_TRUE(WriteFileAtomically(file, RigText(990)).ok());
  Result<CalibrationSlotStore> store = CalibrationSlotStore::Open(file);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  EXPECT_EQ(store->in_use(), "imported");
  EXPECT_FALSE(store->previous());
  Result<std::optional<Rig>> rig = store->InUseRig();
  ASSERT_TRUE(rig.ok());
  EXPECT_EQ(FocalOf(*rig), 990);
}

TEST(CalibrationSlots, ABadIdIsRefused) {
  const std::string file = (fs::path(testing::ProcessTempDir("slots-id")) / "rig.yaml").string();
  Result<CalibrationSlotStore> store = CalibrationSlotStore::Open(file);
  ASSERT_TRUE(store.ok());
  EXPECT_FALSE(store->Apply("../x", RigText(1000), "").ok());
  EXPECT_FALSE(store->Apply("", RigText(1000), "").ok());
  EXPECT_FALSE(store->Apply("ok", "not a rig", "").ok());
  EXPECT_EQ(store->in_use(), "");
}

}  // namespace
}  // namespace ttv
