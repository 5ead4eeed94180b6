// contacts.csv (ReadContactsCsv): one column per foot, values within the force range.
#include "fuzz_target.h"
#include "vikd/io/sequence.h"

VIKD_FUZZ_TARGET(contacts_csv) {
  using vikd::fuzz::Expect;
  const std::string path = vikd::fuzz::WriteInput(data, size, "contacts.csv");
  vikd::fuzz::RunReader("contacts_csv", [&] {
    const vikd::ContactTable table = vikd::ReadContactsCsv(path);
    Expect(!table.feet.empty(), "ReadContactsCsv returned no feet");
    const vikd::PlausibleRanges ranges;
    for (size_t i = 0; i < table.samples.size(); ++i) {
      const vikd::ContactState& s = table.samples[i];
      Expect(s.values.size() == static_cast<Eigen::Index>(table.feet.size()), "wrong value count");
      Expect(s.values.allFinite(), "non-finite contact value");
      Expect(s.values.cwiseAbs().maxCoeff() <= ranges.max_abs_contact_force_n, "beyond range");
      Expect(i == 0 || s.t_ns > table.samples[i - 1].t_ns, "timestamps not increasing");
    }
  });
  return 0;
}
