// Where the installed (or built) programs find their data: the shipped model, configurations,
// robots, the sample sequence and the plotting script.
//
// FindResource looks, in order, in $VIKD_DATA_DIR, in <program dir>/../share/vikd (the install
// layout), and in the source tree the program was built from. The source tree's data/ and
// apps/ folders are both searched there, so "models/displacement.onnx" and "plot_results.py"
// resolve in a build tree and in an install prefix alike.
#pragma once

#include <string>

namespace vikd {

/// The absolute path of `relative` (e.g. "models/displacement.onnx"), or "" if not found.
std::string FindResource(const std::string& relative);

/// The shipped learned-displacement model (FindResource("models/displacement.onnx")).
std::string DefaultModelPath();

}  // namespace vikd
