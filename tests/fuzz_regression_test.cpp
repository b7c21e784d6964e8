// Replays every input kept in tests/fuzz_regressions/<target>/ (inputs that
// once crashed a reader, found by the fuzz targets of fuzz/, plus hand-made
// hostile files) through the same reader and checks as the fuzz target: a
// clean svkit::Error or a valid result, never a crash, sanitizer report or
// another exception. The seed files of fuzz/corpus/<target>/ are valid files
// and must be read without error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "../fuzz/fuzz_readers.h"
#include "test_support.h"

namespace {

namespace fs = std::filesystem;

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

const fs::path kSource = SVKIT_SOURCE_DIR;

class FuzzInputs : public testing::TestWithParam<std::string> {};

TEST_P(FuzzInputs, SavedCrashInputsGiveAnErrorOrAValidResult) {
  const std::string target = GetParam();
  for (const fs::path& f : files_in(kSource / "tests" / "fuzz_regressions" / target)) {
    SCOPED_TRACE(f.string());
    // Printed first: an abort (the fuzz target's failure mode) names the file.
    std::fprintf(stderr, "replaying %s\n", f.c_str());
    const std::string bytes = svkit::test::read_file(f);
    EXPECT_NO_THROW(svkit::fuzz::run_reader(target, bytes));
  }
}

TEST_P(FuzzInputs, SeedFilesAreRead) {
  const std::string target = GetParam();
  const std::vector<fs::path> seeds = files_in(kSource / "fuzz" / "corpus" / target);
  ASSERT_FALSE(seeds.empty()) << "no seed files in fuzz/corpus/" << target;
  for (const fs::path& f : seeds) {
    SCOPED_TRACE(f.string());
    std::fprintf(stderr, "reading seed %s\n", f.c_str());
    const std::string bytes = svkit::test::read_file(f);
    EXPECT_NO_THROW(svkit::fuzz::run_reader(target, bytes, /*must_succeed=*/true));
  }
}

INSTANTIATE_TEST_SUITE_P(Readers, FuzzInputs, testing::ValuesIn(svkit::fuzz::target_names()),
                         [](const testing::TestParamInfo<std::string>& i) { return i.param; });

TEST(FuzzRegressions, EveryTargetFolderIsAKnownTarget) {
  const auto& names = svkit::fuzz::target_names();
  std::size_t inputs = 0;
  for (const auto& e : fs::directory_iterator(kSource / "tests" / "fuzz_regressions")) {
    ASSERT_TRUE(e.is_directory()) << e.path();
    EXPECT_NE(std::find(names.begin(), names.end(), e.path().filename().string()), names.end()) << e.path();
    inputs += files_in(e.path()).size();
  }
  EXPECT_GT(inputs, 0u);
}

}  // namespace
