// Shared support of the fuzz targets in fuzz/ (docs/robustness.md "Fuzzing and sanitizers").
//
// Each target is one file `<name>_fuzzer.cc` that defines its entry with VIKD_FUZZ_TARGET(name).
// Built with clang and -fsanitize=fuzzer (VIKD_BUILD_FUZZERS=ON, fuzz/CMakeLists.txt) the entry
// is libFuzzer's LLVMFuzzerTestOneInput; built for the corpus replay test (VIKD_FUZZ_REPLAY,
// test/CMakeLists.txt) every entry registers itself under its name and fuzz/replay_main.cc runs
// it over fuzz/corpus/<name>/.
//
// The contract every target checks: a reader either succeeds with finite values or throws
// vikd::InputError. Anything else (another exception, a CHECK, a crash, a sanitizer report, a
// non-finite value in a successful result) is a bug and aborts through Bug().
#pragma once

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "vikd/core/error.h"

namespace vikd::fuzz {

using Entry = int (*)(const uint8_t* data, size_t size);

/// Replay build only: registers a target (called by VIKD_FUZZ_TARGET at static initialisation).
bool Register(const char* name, Entry entry);

/// One-time setup shared by libFuzzer and the replay: quiet logging (readers log dropped samples
/// as warnings, which would flood the fuzzer's output) and the scratch folder.
void Init();

/// A scratch folder of this process (created by Init()), with `robot.urdf`, a copy of the
/// shipped robot, for the calibration files that name it.
const std::string& ScratchDir();

/// Writes the input to ScratchDir()/<name> and returns its path (the readers take paths).
std::string WriteInput(const uint8_t* data, size_t size, const std::string& name);
/// Writes a text file into ScratchDir() (the fixed files a target needs beside its input).
std::string WriteScratchFile(const std::string& name, const std::string& text);

/// Reports a contract violation and aborts (libFuzzer saves the input as a crash).
[[noreturn]] void Bug(const std::string& what);
inline void Expect(bool ok, const std::string& what) {
  if (!ok) Bug(what);
}

/// Counts the outcomes of RunReader (the replay prints them, so that a seed the reader rejects
/// is noticed); with VIKD_FUZZ_VERBOSE set, also prints each InputError.
void CountOutcome(bool accepted, const char* error);
struct Outcomes {
  int64_t accepted = 0;
  int64_t rejected = 0;
};
Outcomes TakeOutcomes();

/// Runs `read` and accepts success or InputError; any other exception is a bug.
template <typename F>
void RunReader(const char* target, F&& read) {
  try {
    read();
    CountOutcome(true, nullptr);
  } catch (const InputError& e) {
    // Bad input, reported with file:line:field: the expected outcome for most inputs.
    CountOutcome(false, e.what());
  } catch (const std::exception& e) {
    Bug(std::string(target) + ": a reader threw something other than InputError: " + e.what());
  } catch (...) {
    Bug(std::string(target) + ": a reader threw a non-std exception");
  }
}

}  // namespace vikd::fuzz

#ifdef VIKD_FUZZ_REPLAY
#define VIKD_FUZZ_TARGET(name)                                       \
  static int VikdFuzzEntry_##name(const uint8_t* data, size_t size); \
  [[maybe_unused]] static const bool vikd_fuzz_registered_##name =   \
      ::vikd::fuzz::Register(#name, &VikdFuzzEntry_##name);          \
  static int VikdFuzzEntry_##name(const uint8_t* data, size_t size)
#else
#define VIKD_FUZZ_TARGET(name) \
  extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
#endif
