// Paths for tests: the source tree, and ../shared (real data; tests skip when absent).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace vikd::testing {

inline std::string SourcePath(const std::string& rel) {
  return std::string(VIKD_SOURCE_DIR) + "/" + rel;
}

inline std::string SharedPath(const std::string& rel) {
  return std::string(VIKD_SHARED_DIR) + "/" + rel;
}

namespace internal {

// Removes the test's scratch directories when the process exits, so that
// repeated ctest runs do not fill /tmp (each test runs in its own process).
// Set VIKD_KEEP_TEST_DIRS=1 to keep them for debugging.
class TempDirRegistry {
 public:
  ~TempDirRegistry() {
    if (const char* keep = std::getenv("VIKD_KEEP_TEST_DIRS"); keep && *keep && *keep != '0') {
      return;
    }
    if (::getpid() != owner_) return;  // a forked child (death test) leaves the parent's dirs
    std::error_code ec;                // best effort: a failed removal must not fail the test
    for (const auto& dir : dirs_) std::filesystem::remove_all(dir, ec);
  }
  void Add(const std::filesystem::path& dir) { dirs_.push_back(dir); }

 private:
  std::vector<std::filesystem::path> dirs_;
  pid_t owner_ = ::getpid();
};

inline TempDirRegistry& TempDirs() {
  static TempDirRegistry registry;
  return registry;
}

}  // namespace internal

/// A fresh, empty scratch directory named after the test and the process; it is
/// removed when the process exits.
inline std::string TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("vikd_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  internal::TempDirs().Add(dir);
  return dir.string();
}

}  // namespace vikd::testing

/// Skips the current test with a clear message when a file of ../shared is absent.
#define VIKD_REQUIRE_SHARED(rel)                                                      \
  do {                                                                                \
    if (!std::filesystem::exists(::vikd::testing::SharedPath(rel))) {                 \
      GTEST_SKIP() << "real data not available: " << ::vikd::testing::SharedPath(rel) \
                   << " is absent (needs ../shared beside the checkout)";             \
    }                                                                                 \
  } while (0)
