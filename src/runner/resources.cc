#include "vikd/runner/resources.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

namespace vikd {
namespace {

namespace fs = std::filesystem;

fs::path ProgramDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

}  // namespace

std::string FindResource(const std::string& relative) {
  std::vector<fs::path> roots;
  if (const char* env = std::getenv("VIKD_DATA_DIR"); env != nullptr && *env != '\0') {
    roots.emplace_back(env);
  }
  const fs::path program_dir = ProgramDir();
  if (!program_dir.empty()) roots.push_back(program_dir / ".." / "share" / "vikd");
#ifdef VIKD_SOURCE_DIR
  roots.push_back(fs::path(VIKD_SOURCE_DIR) / "data");
  roots.push_back(fs::path(VIKD_SOURCE_DIR) / "apps");
#endif
  for (const fs::path& root : roots) {
    std::error_code ec;
    const fs::path candidate = root / relative;
    if (fs::is_regular_file(candidate, ec)) return fs::weakly_canonical(candidate).string();
  }
  return "";
}

std::string DefaultModelPath() { return FindResource("models/displacement.onnx"); }

}  // namespace vikd
