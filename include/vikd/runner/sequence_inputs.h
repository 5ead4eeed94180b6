// The measurements of a logged Sequence (io) as the types the estimation modules consume.
#pragma once

#include "vikd/io/sequence.h"
#include "vikd/legs/leg_odometry_runner.h"

namespace vikd {

/// The leg-odometry inputs of a sequence (pointers into `sequence`, which must outlive them).
LegLogs LegLogsOf(const Sequence& sequence);

}  // namespace vikd
