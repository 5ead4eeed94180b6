// The paper's estimators as named presets (docs/estimation.md "Presets") and the estimator
// configuration file.
#pragma once

#include <set>
#include <string>
#include <vector>

#include "vikd/runner/estimator_runner.h"

namespace vikd {

/// Every preset name vikd_run accepts, in the paper's order.
const std::vector<std::string>& KnownPresets();

/// Fills `config` for a preset. Returns false with a message listing the known presets for an
/// unknown name, or saying what is missing for a preset this build does not implement.
bool MakePreset(const std::string& name, EstimatorConfig* config, std::string* why);

/// Applies an estimator configuration YAML (keys mirror SmootherOptions; see
/// docs/estimation.md) on top of `config`. Throws InputError naming file, line and field.
void ApplyConfigYaml(const std::string& path, EstimatorConfig* config);
/// Every key of the configuration file, as the readers of ApplyConfigYaml ask for them (the
/// schema has one source: the code that reads it); any other key is rejected.
const std::set<std::string>& KnownConfigKeys();

}  // namespace vikd
