#include "vikd/io/csv.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "io_test_util.h"
#include "test_paths.h"
#include "vikd/core/error.h"

namespace vikd {
namespace {

using ::testing::HasSubstr;
using ::vikd::testing::ExpectInputError;

TEST(ParseNumbers, AcceptsDecimalExponentAndSign) {
  double v = 0;
  EXPECT_TRUE(ParseDouble("1.5", &v));
  EXPECT_EQ(v, 1.5);
  EXPECT_TRUE(ParseDouble("+2e-3", &v));
  EXPECT_EQ(v, 2e-3);
  EXPECT_TRUE(ParseDouble("-0.25E+2", &v));
  EXPECT_EQ(v, -25.0);
  EXPECT_TRUE(ParseDouble(".5", &v));
  EXPECT_EQ(v, 0.5);
  EXPECT_FALSE(ParseDouble("", &v));
  EXPECT_FALSE(ParseDouble("1.5x", &v));
  EXPECT_FALSE(ParseDouble("abc", &v));
  EXPECT_FALSE(ParseDouble("1,5", &v));
  EXPECT_FALSE(ParseDouble("0x10", &v));
  // Non-finite values parse, and callers reject them.
  EXPECT_TRUE(ParseDouble("nan", &v));
  EXPECT_TRUE(std::isnan(v));
  EXPECT_TRUE(ParseDouble("1e400", &v));
  EXPECT_TRUE(std::isinf(v));
  EXPECT_TRUE(ParseDouble("1e-400", &v));  // underflow: a tiny number
  EXPECT_EQ(v, 0.0);
  // Found in the review for the fuzz targets (fuzz/csv_reader replays them): an out-of-range
  // number followed by text was accepted as the number, and a second sign after '+' was read as
  // the sign.
  EXPECT_FALSE(ParseDouble("1e-400abc", &v));
  EXPECT_FALSE(ParseDouble("1e400x", &v));
  EXPECT_FALSE(ParseDouble("+-1.5", &v));
  EXPECT_FALSE(ParseDouble("++1.5", &v));
  EXPECT_FALSE(ParseDouble("+", &v));

  int64_t i = 0;
  EXPECT_TRUE(ParseInt64("1403715524912143104", &i));
  EXPECT_EQ(i, 1403715524912143104LL);
  EXPECT_TRUE(ParseInt64("-7", &i));
  EXPECT_EQ(i, -7);
  EXPECT_FALSE(ParseInt64("1.5", &i));
  EXPECT_FALSE(ParseInt64("1e9", &i));
  EXPECT_FALSE(ParseInt64("99999999999999999999", &i));  // overflow
  EXPECT_FALSE(ParseInt64("", &i));
  EXPECT_FALSE(ParseInt64("+-7", &i));
  EXPECT_TRUE(ParseInt64("+7", &i));
  EXPECT_EQ(i, 7);
}

TEST(FormatDouble, RoundTripsExactly) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-300, 300);
  for (int k = 0; k < 20000; ++k) {
    const double x = std::ldexp(mantissa(rng), exponent(rng));
    double y = 0;
    ASSERT_TRUE(ParseDouble(FormatDouble(x), &y)) << FormatDouble(x);
    ASSERT_EQ(x, y) << FormatDouble(x);
  }
  for (double x : {0.0, -0.0, 1.0 / 3.0, std::numeric_limits<double>::min(),
                   std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max()}) {
    double y = 1;
    ASSERT_TRUE(ParseDouble(FormatDouble(x), &y));
    EXPECT_EQ(x, y);
    EXPECT_EQ(std::signbit(x), std::signbit(y));
  }
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  EXPECT_EQ(FormatDouble(400.0), "400");
}

TEST(CsvReader, ReadsRowsWithCrlfSpacesAndTrailingEmptyLines) {
  CsvReader csv = CsvReader::FromString("# t_ns , a,b\r\n1, 2.5 ,x\r\n2,3,y\r\n\r\n\n", "m.csv");
  ASSERT_EQ(csv.NumColumns(), 3);
  EXPECT_EQ(csv.columns()[0], "t_ns");
  EXPECT_EQ(csv.columns()[1], "a");
  EXPECT_EQ(csv.ColumnIndex("b"), 2);
  EXPECT_EQ(csv.ColumnIndex("c"), -1);
  ASSERT_TRUE(csv.Next());
  EXPECT_EQ(csv.line(), 2);
  EXPECT_EQ(csv.Int64(0), 1);
  EXPECT_EQ(csv.Double(1), 2.5);
  EXPECT_EQ(csv.Text(2), "x");
  ASSERT_TRUE(csv.Next());
  EXPECT_EQ(csv.line(), 3);
  EXPECT_EQ(csv.Text(2), "y");
  EXPECT_FALSE(csv.Next());
  EXPECT_EQ(csv.rows_read(), 2);
}

TEST(CsvReader, Utf8ByteOrderMarkIsSkipped) {
  CsvReader csv = CsvReader::FromString("\xEF\xBB\xBF#t_ns,a\n1,2\n", "bom.csv");
  EXPECT_EQ(csv.columns()[0], "t_ns");
  ASSERT_TRUE(csv.Next());
  EXPECT_EQ(csv.Int64(0), 1);
}

TEST(CsvReader, NoFinalNewlineIsFine) {
  CsvReader csv = CsvReader::FromString("#t_ns,a\n1,2", "m.csv");
  ASSERT_TRUE(csv.Next());
  EXPECT_EQ(csv.Double(1), 2.0);
  EXPECT_FALSE(csv.Next());
}

TEST(CsvReader, RejectsBadHeaders) {
  ExpectInputError([] { CsvReader::FromString("", "e.csv"); }, "e.csv", 1, "",
                   {"empty file", "'#'"});
  ExpectInputError([] { CsvReader::FromString("t_ns,a\n1,2\n", "h.csv"); }, "h.csv", 1, "",
                   {"expected a header line starting with '#'", "got 't_ns,a'"});
  ExpectInputError([] { CsvReader::FromString("#t_ns,,a\n", "h.csv"); }, "h.csv", 1, "",
                   {"header column 2 is empty"});
  ExpectInputError([] { CsvReader::FromString("#t_ns,a,a\n", "h.csv"); }, "h.csv", 1, "a",
                   {"twice"});
}

TEST(CsvReader, RejectsWrongCellCountAndEmptyLinesInside) {
  {
    CsvReader csv = CsvReader::FromString("#t_ns,a,b\n1,2,3\n2,3\n", "c.csv");
    ASSERT_TRUE(csv.Next());
    ExpectInputError([&] { csv.Next(); }, "c.csv", 3, "", {"expected 3", "got 2"});
  }
  {
    CsvReader csv = CsvReader::FromString("#t_ns,a\n1,2,3\n", "c.csv");
    ExpectInputError([&] { csv.Next(); }, "c.csv", 2, "", {"expected 2", "got 3"});
  }
  {
    CsvReader csv = CsvReader::FromString("#t_ns,a\n1,2\n\n3,4\n", "c.csv");
    ASSERT_TRUE(csv.Next());
    ExpectInputError([&] { csv.Next(); }, "c.csv", 3, "", {"empty line inside the data"});
  }
}

TEST(CsvReader, TypedCellsNameLineAndColumn) {
  CsvReader csv = CsvReader::FromString("#t_ns,ax,name\n1.5,nan,\n", "imu.csv");
  ASSERT_TRUE(csv.Next());
  ExpectInputError([&] { csv.Int64(0); }, "imu.csv", 2, "t_ns",
                   {"expected an integer", "got '1.5'"});
  ExpectInputError([&] { csv.Double(1); }, "imu.csv", 2, "ax",
                   {"imu.csv:2: field 'ax': expected a finite number, got 'nan'"});
  ExpectInputError([&] { csv.Text(2); }, "imu.csv", 2, "name", {"empty cell"});
}

TEST(CsvReader, MissingFile) {
  ExpectInputError([] { CsvReader csv("/nonexistent/dir/imu.csv"); }, "/nonexistent/dir/imu.csv", 0,
                   "", {"does not exist"});
}

TEST(MapCsvColumns, RequiredOptionalGroupsAndUnknown) {
  {
    CsvReader csv = CsvReader::FromString("#t,b,a,x,y\n", "m.csv");
    const std::vector<int> c = MapCsvColumns(csv, {"t", "a", "b"}, {{"x", "y"}, {"z"}});
    EXPECT_EQ(c, (std::vector<int>{0, 2, 1, 3, 4, -1}));
  }
  {
    CsvReader csv = CsvReader::FromString("#t,a,x\n", "m.csv");
    ExpectInputError(
        [&] {
          MapCsvColumns(csv, {"t", "a", "b"});
        },
        "m.csv", 1, "x", {"unknown column", "#t,a,b"});
  }
  {
    CsvReader csv = CsvReader::FromString("#t,a\n", "m.csv");
    ExpectInputError(
        [&] {
          MapCsvColumns(csv, {"t", "a", "b"});
        },
        "m.csv", 1, "b", {"missing column"});
  }
  {
    CsvReader csv = CsvReader::FromString("#t,a,b,x\n", "m.csv");
    ExpectInputError(
        [&] {
          MapCsvColumns(csv, {"t", "a", "b"}, {{"x", "y"}});
        },
        "m.csv", 1, "y", {"together or not at all"});
  }
  {
    CsvReader csv = CsvReader::FromString("#a,t,b\n", "m.csv");
    ExpectInputError(
        [&] {
          MapCsvColumns(csv, {"t", "a", "b"});
        },
        "m.csv", 1, "a", {"first column must be 't'"});
  }
}

TEST(CsvReader, StripsEurocUnits) {
  CsvReader csv = CsvReader::FromString("#timestamp [ns],w_RS_S_x [rad s^-1], p [m]\n", "e.csv");
  csv.StripColumnUnits();
  EXPECT_EQ(csv.columns(), (std::vector<std::string>{"timestamp", "w_RS_S_x", "p"}));
}

TEST(TimestampOrderCheck, RejectsBackwardsAndRepeats) {
  CsvReader csv = CsvReader::FromString("#t_ns\n5\n7\n7\n6\n", "t.csv");
  TimestampOrderCheck strict;
  ASSERT_TRUE(csv.Next());
  strict.Check(csv, 0, csv.Int64(0));
  ASSERT_TRUE(csv.Next());
  strict.Check(csv, 0, csv.Int64(0));
  ASSERT_TRUE(csv.Next());
  ExpectInputError([&] { strict.Check(csv, 0, csv.Int64(0)); }, "t.csv", 4, "t_ns",
                   {"repeats", "line 3"});
  TimestampOrderCheck relaxed(/*allow_repeats=*/true);
  relaxed.Check(csv, 0, 7);
  relaxed.Check(csv, 0, 7);
  ASSERT_TRUE(csv.Next());
  ExpectInputError([&] { relaxed.Check(csv, 0, csv.Int64(0)); }, "t.csv", 5, "t_ns",
                   {"backwards", "got 6"});
}

}  // namespace
}  // namespace vikd
