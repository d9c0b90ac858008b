#include "core/status.h"

#include <gtest/gtest.h>

namespace ttv {
namespace {

Result<int> Half(int x) {
  if (x % 2 != 0) return Status::Invalid(StrCat(x, " is odd"));
  return x / 2;
}

TEST(Status, ResultCarriesValueOrError) {
  EXPECT_EQ(*Half(8), 4);
  const Result<int> odd = Half(3);
  ASSERT_FALSE(odd.ok());
  EXPECT_EQ(odd.status().message(), "3 is odd");
  EXPECT_EQ(odd.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(StatusCodeName(odd.status().code()), "invalid_argument");
}

TEST(Status, FieldAndPrefix) {
  const Status status = Status::BadField("port", "must be <= 65535, got 70000");
  EXPECT_EQ(status.ToString(), "port: must be <= 65535, got 70000");
  EXPECT_EQ(status.WithPrefix("server").ToString(), "server: port: must be <= 65535, got 70000");
  EXPECT_TRUE(Status::Ok().WithPrefix("x").ok());
}

TEST(Status, ValueOfAnErrorAborts) {
  EXPECT_DEATH({ (void)Half(1).value(); }, "1 is odd");
}

}  // namespace
}  // namespace ttv
