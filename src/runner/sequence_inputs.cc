#include "vikd/runner/sequence_inputs.h"

namespace vikd {

LegLogs LegLogsOf(const Sequence& seq) {
  LegLogs logs;
  logs.joint_names = &seq.joints.names;
  logs.joints = &seq.joints.samples;
  logs.contact_feet = &seq.contacts.feet;
  logs.contacts = &seq.contacts.samples;
  logs.imu = &seq.imu;
  return logs;
}

}  // namespace vikd
