#include <gflags/gflags.h>
#include <glog/logging.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "fuzz_target.h"

namespace vikd::fuzz {
namespace {

namespace fs = std::filesystem;

std::string& MutableScratchDir() {
  static std::string dir;
  return dir;
}

void RemoveScratchDir() {
  std::error_code ec;
  if (!MutableScratchDir().empty()) fs::remove_all(MutableScratchDir(), ec);
}

}  // namespace

void Init() {
  if (!MutableScratchDir().empty()) return;
  // Readers log each dropped IMU sample as a warning; at fuzzing speed that is megabytes.
  FLAGS_minloglevel = google::GLOG_ERROR;
  // /dev/shm keeps the per-input file writes off the disk when it exists.
  const fs::path base =
      fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
  const fs::path dir = base / ("vikd_fuzz_" + std::to_string(getpid()));
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) Bug("cannot create the scratch folder " + dir.string() + ": " + ec.message());
  fs::copy_file(fs::path(VIKD_SOURCE_DIR) / "data/robots/anymal_c_class.urdf", dir / "robot.urdf",
                fs::copy_options::overwrite_existing, ec);
  if (ec) Bug("cannot copy the shipped URDF into " + dir.string() + ": " + ec.message());
  MutableScratchDir() = dir.string();
  std::atexit(RemoveScratchDir);
}

const std::string& ScratchDir() {
  Init();
  return MutableScratchDir();
}

std::string WriteScratchFile(const std::string& name, const std::string& text) {
  const std::string path = ScratchDir() + "/" + name;
  std::error_code ec;
  fs::create_directories(fs::path(path).parent_path(), ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) Bug("cannot write " + path);
  return path;
}

std::string WriteInput(const uint8_t* data, size_t size, const std::string& name) {
  return WriteScratchFile(name, std::string(reinterpret_cast<const char*>(data), size));
}

namespace {
Outcomes& MutableOutcomes() {
  static Outcomes outcomes;
  return outcomes;
}
}  // namespace

void CountOutcome(bool accepted, const char* error) {
  ++(accepted ? MutableOutcomes().accepted : MutableOutcomes().rejected);
  static const bool verbose = std::getenv("VIKD_FUZZ_VERBOSE") != nullptr;
  if (verbose && error != nullptr) std::fprintf(stderr, "  InputError: %s\n", error);
}

Outcomes TakeOutcomes() {
  const Outcomes o = MutableOutcomes();
  MutableOutcomes() = Outcomes();
  return o;
}

void Bug(const std::string& what) {
  std::fprintf(stderr, "vikd fuzz: BUG: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace vikd::fuzz

#ifndef VIKD_FUZZ_REPLAY
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  vikd::fuzz::Init();
  return 0;
}
#endif
