// The scene contract the code cites is docs/SCENE-CONVENTIONS.md, a copy of
// the shared one: this test fails the day the two drift apart.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "tests/support/shared_data.h"

namespace dtracer {
namespace {

std::string file_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(SceneContract, TheRepositoryCopyIsTheSharedContract) {
  const auto shared = shared_data("SCENE-CONVENTIONS.md");
  if (!shared) GTEST_SKIP() << "the shared data is absent";
  const std::string copy =
      file_bytes(std::filesystem::path(DTRACER_SOURCE_DIR) / "docs" / "SCENE-CONVENTIONS.md");
  ASSERT_FALSE(copy.empty()) << "docs/SCENE-CONVENTIONS.md is missing";
  EXPECT_EQ(copy, file_bytes(*shared))
      << "docs/SCENE-CONVENTIONS.md differs from the shared contract: copy it again";
}

}  // namespace
}  // namespace dtracer
