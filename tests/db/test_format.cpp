// db/format: exact, locale-independent table / CSV / JSON output.
#include <gtest/gtest.h>

#include <clocale>
#include <cstdlib>
#include <limits>
#include <locale>
#include <stdexcept>
#include <string>

#include "format.h"

namespace segwave::db {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A four-column table shaped like the start of `query fig2`, for the formatting rules alone.
struct Four {
  double ratio, q, err;
  int64_t runs;
};
Table four(const std::vector<Four>& rows) {
  Table t{{"density_ratio", "q_inf", "q_inf_stderr", "runs"}, {}};
  for (const Four& r : rows) t.rows.push_back({r.ratio, r.q, r.err, r.runs});
  return t;
}

TEST(FormatNumber, WritesTheShortestDecimalThatRoundTrips) {
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(format_number(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(format_number(1e-5), "1e-05");
  EXPECT_EQ(format_number(2.0), "2");
  EXPECT_EQ(format_number(-0.0), "-0");
  EXPECT_EQ(format_number(123456789.0), "123456789");
  EXPECT_EQ(format_number(kNaN), "null");
  EXPECT_EQ(format_number(std::numeric_limits<double>::infinity()), "null");
  for (const double v : {0.1, 1.0 / 3.0, 6.02214076e23, 5e-324, 0.6000000000000001})
    EXPECT_EQ(std::strtod(format_number(v).c_str(), nullptr), v);
}

TEST(FormatRows, Fig2KeepsItsFirstFourColumnsAndAppendsThePlateauObservables) {
  // density_ratio,q_inf,q_inf_stderr,runs first (what scripts and users read), then a mean and
  // a standard error per further plateau observable of the registry.
  Fig2Row a{0.5, 0.05, 0.01, 2, {}, {}};
  Fig2Row b{2.0, 0.6, kNaN, 1, {}, {}};
  std::string header = "density_ratio,q_inf,q_inf_stderr,runs";
  std::string empty;
  for (std::size_t k = 1; k < plateau_observables().size(); ++k) {
    const std::string base(kObservables[plateau_observables()[k]].plateau);
    header += "," + base + "," + base + "_stderr";
    empty += ",,";
    a.mean.push_back(0.25);
    a.standard_error.push_back(0.125);
  }
  std::string a_extra;
  for (std::size_t k = 1; k < plateau_observables().size(); ++k) a_extra += ",0.25,0.125";
  EXPECT_EQ(format_rows(std::vector<Fig2Row>{a, b}, OutputFormat::csv),
            header + "\n0.5,0.05,0.01,2" + a_extra + "\n2,0.6,,1" + empty + "\n");
  EXPECT_NE(header.find(",q_excess_inf,q_excess_inf_stderr,q_floor_inf,"), std::string::npos) << header;
}

TEST(FormatRows, JsonIsAnArrayOfObjectsWithNullForNaN) {
  const Table rows = four({{0.5, 0.05, kNaN, 1}});
  EXPECT_EQ(format_rows(rows, OutputFormat::json),
            "[\n  {\"density_ratio\": 0.5, \"q_inf\": 0.05, \"q_inf_stderr\": null, \"runs\": 1}\n]\n");
  EXPECT_EQ(format_rows(four({}), OutputFormat::json), "[]\n");
}

TEST(FormatRows, TableAlignsNumbersRightAndRoundsToSixDigits) {
  const Table rows = four({{0.5, 1.0 / 3.0, 0.0123456789, 12}, {2.0, 0.6, kNaN, 1}});
  EXPECT_EQ(format_rows(rows, OutputFormat::table),
            "density_ratio     q_inf  q_inf_stderr  runs\n"
            "-------------  --------  ------------  ----\n"
            "          0.5  0.333333     0.0123457    12\n"
            "            2       0.6             -     1\n");
}

TEST(FormatRows, CsvQuotesTextWithCommasQuotesOrNewlines) {
  Table t{{"a", "b"}, {{std::string("x,y"), std::string("say \"hi\"\nbye")}, {Cell{}, int64_t{3}}}};
  EXPECT_EQ(format_rows(t, OutputFormat::csv), "a,b\n\"x,y\",\"say \"\"hi\"\"\nbye\"\n,3\n");
  EXPECT_EQ(format_rows(t, OutputFormat::json),
            "[\n  {\"a\": \"x,y\", \"b\": \"say \\\"hi\\\"\\nbye\"},\n  {\"a\": null, \"b\": 3}\n]\n");
}

// A C++ locale writing 1.234,5: what iostream-based formatting would pick up.
struct CommaDecimal : std::numpunct<char> {
  char do_decimal_point() const override { return ','; }
  char do_thousands_sep() const override { return '.'; }
  std::string do_grouping() const override { return "\3"; }
};

TEST(FormatRows, OutputDoesNotDependOnTheGlobalCppLocale) {
  const Table rows = four({{0.5, 1234.5, 0.125, 2000}});
  const std::string csv = format_rows(rows, "csv");
  const std::string table = format_rows(rows, "table");
  const std::string json = format_rows(rows, "json");
  const std::locale old = std::locale::global(std::locale(std::locale::classic(), new CommaDecimal));
  const std::string csv_comma = format_rows(rows, "csv");
  const std::string table_comma = format_rows(rows, "table");
  const std::string json_comma = format_rows(rows, "json");
  std::locale::global(old);
  EXPECT_EQ(csv, "density_ratio,q_inf,q_inf_stderr,runs\n0.5,1234.5,0.125,2000\n");
  EXPECT_EQ(csv_comma, csv);
  EXPECT_EQ(table_comma, table);
  EXPECT_EQ(json_comma, json);
}

TEST(FormatRows, OutputDoesNotDependOnTheCLocale) {
  const Table rows = four({{0.5, 0.25, 0.125, 2}});
  const std::string csv = format_rows(rows, "csv");
  const std::string table = format_rows(rows, "table");
  const char* old = std::setlocale(LC_ALL, nullptr);
  const std::string saved = old ? old : "C";
  if (!std::setlocale(LC_ALL, "de_DE.UTF-8") && !std::setlocale(LC_ALL, "fr_FR.UTF-8"))
    GTEST_SKIP() << "no locale with a decimal comma installed";
  const std::string csv_de = format_rows(rows, "csv");
  const std::string table_de = format_rows(rows, "table");
  std::setlocale(LC_ALL, saved.c_str());
  EXPECT_EQ(csv_de, csv);
  EXPECT_EQ(table_de, table);
}

TEST(FormatRows, RejectsAnUnknownFormatAndARowOfTheWrongWidth) {
  EXPECT_THROW(output_format_from_name("xml"), std::invalid_argument);
  EXPECT_THROW(format_rows(Table{{"a", "b"}, {{int64_t{1}}}}, OutputFormat::csv), std::invalid_argument);
}

TEST(AxesJson, WritesNamesInOrderWithRoundTripNumbers) {
  EXPECT_EQ(axes_json({}), "{}");
  EXPECT_EQ(axes_json({{"numerics.stiffness_scale", 0.1}, {"drum.omega", 1.5}}),
            "{\"numerics.stiffness_scale\":0.1,\"drum.omega\":1.5}");
}

// Flag and name axes (docs/sweep-files.md): JSON booleans and strings, so json_extract gives
// 0 / 1 and the name.
TEST(AxesJson, WritesFlagsAsBooleansAndNamesAsStrings) {
  EXPECT_EQ(axes_json({{"contact.rotation", AxisValue(false)},
                       {"numerics.integrator", AxisValue(std::string("predictor_verlet"))},
                       {"numerics.steps_per_contact", AxisValue(10.0)}}),
            "{\"contact.rotation\":false,\"numerics.integrator\":\"predictor_verlet\",\"numerics.steps_per_contact\":10}");
}

TEST(RunStatusNames, RoundTripAndRejectUnknownNames) {
  for (const RunStatus s :
       {RunStatus::pending, RunStatus::running, RunStatus::done, RunStatus::failed, RunStatus::interrupted})
    EXPECT_EQ(run_status_from_name(run_status_name(s)), s);
  EXPECT_THROW(run_status_from_name("finished"), std::invalid_argument);
}

}  // namespace
}  // namespace segwave::db
