// Replays the committed corpora through every fuzz target without libFuzzer (ctest
// `fuzz_corpus_replay`, built with the normal compiler), so that inputs which once crashed a
// reader keep being checked in every build.
//
//   vikd_fuzz_replay <corpus folder> [target ...]
//
// Each target runs over every file in <corpus folder>/<target>/; a target without corpus files
// is an error (a missing folder would silently test nothing). Exit status 0 when every input
// passed; a contract violation aborts (fuzz_target.h).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "fuzz_target.h"

namespace vikd::fuzz {
namespace {

std::map<std::string, Entry>& Targets() {
  static std::map<std::string, Entry> targets;
  return targets;
}

std::vector<std::string> CorpusFiles(const std::filesystem::path& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (entry.is_regular_file()) files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

bool Register(const char* name, Entry entry) {
  Targets()[name] = entry;
  return true;
}

}  // namespace vikd::fuzz

int main(int argc, char** argv) {
  using vikd::fuzz::Targets;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s <corpus folder> [target ...]\n", argv[0]);
    return 2;
  }
  vikd::fuzz::Init();
  std::vector<std::string> names(argv + 2, argv + argc);
  if (names.empty()) {
    for (const auto& [name, entry] : Targets()) names.push_back(name);
  }
  int failures = 0;
  for (const std::string& name : names) {
    const auto it = Targets().find(name);
    if (it == Targets().end()) {
      std::fprintf(stderr, "unknown fuzz target '%s'\n", name.c_str());
      ++failures;
      continue;
    }
    const std::vector<std::string> files =
        vikd::fuzz::CorpusFiles(std::filesystem::path(argv[1]) / name);
    if (files.empty()) {
      std::fprintf(stderr, "%s: no corpus files in %s/%s\n", name.c_str(), argv[1], name.c_str());
      ++failures;
      continue;
    }
    const auto start = std::chrono::steady_clock::now();
    for (const std::string& file : files) {
      std::ifstream in(file, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)),
                              std::istreambuf_iterator<char>());
      it->second(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    const vikd::fuzz::Outcomes o = vikd::fuzz::TakeOutcomes();
    std::printf("%-18s %4zu inputs passed: %lld read, %lld rejected with InputError (%.0f ms)\n",
                name.c_str(), files.size(), static_cast<long long>(o.accepted),
                static_cast<long long>(o.rejected), ms);
  }
  return failures == 0 ? 0 : 1;
}
