// The generic CSV layer (CsvReader::FromString) with every typed accessor on every cell.
#include <cmath>

#include "fuzz_target.h"
#include "vikd/io/csv.h"

VIKD_FUZZ_TARGET(csv_reader) {
  using vikd::fuzz::Expect;
  vikd::fuzz::RunReader("csv_reader", [&] {
    vikd::CsvReader csv = vikd::CsvReader::FromString(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz.csv");
    csv.StripColumnUnits();
    while (csv.Next()) {
      for (int c = 0; c < csv.NumColumns(); ++c) {
        try {
          const double v = csv.Double(c);
          Expect(std::isfinite(v), "CsvReader::Double returned a non-finite value");
        } catch (const vikd::InputError&) {
        }
        try {
          csv.Int64(c);
        } catch (const vikd::InputError&) {
        }
      }
    }
  });
  return 0;
}
