// Flag parsing shared by the programs in apps/: --help that lists the program's own flags first,
// and the command line as typed (for the run records).
#pragma once

#include <gflags/gflags.h>
#include <malloc.h>

#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace vikd::app {

// CHOLMOD (SuiteSparse) starts its own OpenMP threads whatever Ceres' num_threads says, and
// glibc hands memory back to the OS after every solve; both cost more than the solve itself on
// a window this small (docs/RESULTS.md). The estimator programs run single-threaded, without
// trimming.
inline void UseEstimatorProcessSettings() {
  setenv("OMP_NUM_THREADS", "1", 0);
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_MMAP_THRESHOLD, 64 * 1024 * 1024);
}

// gflags' --help lists every linked flag grouped by source file, and glog's ~30 flags come
// before the program's own. Here --help prints the usage and the program's flags (those
// defined in `main_file`, i.e. __FILE__ of the program), and points to --helpfull for the rest;
// --helpfull, --helpshort, --version etc. keep their gflags meaning. Returns true when help was
// printed (the program then exits 0).
inline bool ParseFlags(int* argc, char*** argv, const char* main_file) {
  gflags::ParseCommandLineNonHelpFlags(argc, argv, true);
  std::string help;
  if (gflags::GetCommandLineOption("help", &help) && help == "true") {
    std::vector<gflags::CommandLineFlagInfo> flags;
    gflags::GetAllFlags(&flags);
    std::cout << gflags::ProgramInvocationShortName() << ": " << gflags::ProgramUsage()
              << "\n\n  Flags:\n";
    for (const auto& flag : flags) {
      if (flag.filename == main_file) std::cout << gflags::DescribeOneFlag(flag);
    }
    std::cout << "\n  Logging (glog) and gflags' own flags: --helpfull\n";
    return true;
  }
  gflags::HandleCommandLineHelpFlags();
  return false;
}

// A comma-separated flag value as its non-empty items.
inline std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// The command line as a shell would take it back: arguments with spaces or shell
// metacharacters in single quotes.
inline std::string CommandLine(int argc, char** argv) {
  std::string line;
  for (int i = 0; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg.empty() || arg.find_first_of(" \t\n'\"\\$`*?!;&|<>()[]{}#~") != std::string::npos) {
      std::string quoted = "'";
      for (char c : arg) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
      arg = quoted + "'";
    }
    line += (i == 0 ? "" : " ") + arg;
  }
  return line;
}

}  // namespace vikd::app
