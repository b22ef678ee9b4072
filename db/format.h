// Query output as an aligned table, CSV or JSON. Byte-identical for identical data, independent
// of the locale: csv and json write every double as its shortest decimal that reads back to the
// same bits (std::to_chars); the table rounds to 6 significant digits for the eye.
// NaN / NULL: empty field (csv), null (json), "-" (table). Details in docs/database.md.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "params.h"
#include "records.h"

namespace segwave::db {

enum class OutputFormat : int { table, csv, json };

const char* output_format_name(OutputFormat format);
// "table", "csv" or "json"; throws std::invalid_argument listing them otherwise.
OutputFormat output_format_from_name(std::string_view name);

// A cell: NULL, integer, double (NaN and infinities print as NULL) or text.
using Cell = std::variant<std::monostate, int64_t, double, std::string>;

struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<Cell>> rows;   // each as long as columns
};

std::string format_rows(const Table& table, OutputFormat format);
std::string format_rows(const Table& table, std::string_view format);

// Column sets: fig2 "density_ratio,q_inf,q_inf_stderr,runs" then "<plateau>,<plateau>_stderr"
// for each further plateau observable of the registry (q_excess_inf, ...); status
// "key,density_ratio,replica,status,step,total_steps,time,duration,progress,
// particle_steps_per_s,q_inf,q_inf_stderr,error". (front, profile, samples: Database returns tables.)
Table to_table(const std::vector<Fig2Row>& rows);
Table to_table(const std::vector<StatusRow>& rows);

template <class Row>
std::string format_rows(const std::vector<Row>& rows, OutputFormat format) {
  return format_rows(to_table(rows), format);
}
template <class Row>
std::string format_rows(const std::vector<Row>& rows, std::string_view format) {
  return format_rows(to_table(rows), format);
}

// A JSON string literal of `s` (quotes, backslashes and control characters escaped).
std::string json_string(const std::string& s);

// Shortest round-trip decimal of a finite double ("0.1", "1e-05", "-0"); "null" otherwise.
std::string format_number(double value);

// A JSON object of name -> value pairs in the given order: numbers as format_number, flags as
// true / false, names as strings: {"numerics.stiffness_scale":0.1,"numerics.integrator":
// "predictor_verlet"}. For RunRow::axes_json.
std::string axes_json(const std::vector<std::pair<std::string, AxisValue>>& axes);

}  // namespace segwave::db
