// Paths for tests: the source tree, and ../shared (real data; tests skip when absent).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace vikd::testing {

inline std::string SourcePath(const std::string& rel) {
  return std::string(VIKD_SOURCE_DIR) + "/" + rel;
}

inline std::string SharedPath(const std::string& rel) {
  return std::string(VIKD_SHARED_DIR) + "/" + rel;
}

inline std::string TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("vikd_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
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
