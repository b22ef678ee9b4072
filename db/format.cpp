#include "format.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <system_error>

namespace segwave::db {

namespace {

// Shortest round-trip form, or rounded to `precision` significant digits when > 0.
std::string double_text(double v, int precision) {
  char buf[64];
  const std::to_chars_result r = precision > 0
                                     ? std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, precision)
                                     : std::to_chars(buf, buf + sizeof buf, v);
  if (r.ec != std::errc()) throw std::logic_error("to_chars failed");
  return std::string(buf, r.ptr);
}

bool is_null(const Cell& c) {
  if (std::holds_alternative<std::monostate>(c)) return true;
  if (const double* d = std::get_if<double>(&c)) return !std::isfinite(*d);
  return false;
}

bool is_text(const Cell& c) { return std::holds_alternative<std::string>(c); }

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos && (s.empty() || (s.front() != ' ' && s.back() != ' ')))
    return s;
  std::string out = "\"";
  for (const char ch : s) out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return out + "\"";
}

// Cell text: `precision` 0 = round trip. NULL gives `null_text`.
std::string cell_text(const Cell& c, int precision, const std::string& null_text) {
  if (is_null(c)) return null_text;
  if (const int64_t* i = std::get_if<int64_t>(&c)) return std::to_string(*i);
  if (const double* d = std::get_if<double>(&c)) return double_text(*d, precision);
  return std::get<std::string>(c);
}

void check_shape(const Table& t) {
  for (const auto& row : t.rows)
    if (row.size() != t.columns.size())
      throw std::invalid_argument("format_rows: a row has " + std::to_string(row.size()) + " cells, the table " +
                                  std::to_string(t.columns.size()) + " columns");
}

std::string format_csv(const Table& t) {
  std::string out;
  for (std::size_t j = 0; j < t.columns.size(); ++j) {
    if (j) out += ',';
    out += csv_field(t.columns[j]);
  }
  out += "\n";
  for (const auto& row : t.rows) {
    for (std::size_t j = 0; j < row.size(); ++j) {
      if (j) out += ",";
      out += is_text(row[j]) ? csv_field(std::get<std::string>(row[j])) : cell_text(row[j], 0, "");
    }
    out += "\n";
  }
  return out;
}

std::string format_json(const Table& t) {
  if (t.rows.empty()) return "[]\n";
  std::string out = "[\n";
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    out += "  {";
    for (std::size_t j = 0; j < t.columns.size(); ++j) {
      const Cell& c = t.rows[i][j];
      if (j) out += ", ";
      out += json_string(t.columns[j]);
      out += ": ";
      out += is_text(c) ? json_string(std::get<std::string>(c)) : cell_text(c, 0, "null");
    }
    out += i + 1 < t.rows.size() ? "},\n" : "}\n";
  }
  return out + "]\n";
}

std::string format_table(const Table& t) {
  const std::size_t n = t.columns.size();
  std::vector<std::vector<std::string>> text(t.rows.size(), std::vector<std::string>(n));
  std::vector<std::size_t> width(n);
  std::vector<bool> right(n, true);  // numbers right-aligned, text left-aligned
  for (std::size_t j = 0; j < n; ++j) {
    width[j] = t.columns[j].size();
    for (std::size_t i = 0; i < t.rows.size(); ++i) {
      std::string s = cell_text(t.rows[i][j], 6, "-");
      for (char& ch : s)
        if (ch == '\n' || ch == '\r' || ch == '\t') ch = ' ';
      if (is_text(t.rows[i][j])) right[j] = false;
      width[j] = std::max(width[j], s.size());
      text[i][j] = std::move(s);
    }
  }
  const auto line = [&](const std::vector<std::string>& cells) {
    std::string out;
    for (std::size_t j = 0; j < n; ++j) {
      if (j) out += "  ";
      const std::string pad(width[j] - cells[j].size(), ' ');
      out += right[j] ? pad + cells[j] : cells[j] + pad;
    }
    while (!out.empty() && out.back() == ' ') out.pop_back();
    return out + "\n";
  };
  std::string out = line(t.columns);
  std::vector<std::string> rule(n);
  for (std::size_t j = 0; j < n; ++j) rule[j] = std::string(width[j], '-');
  out += line(rule);
  for (const auto& row : text) out += line(row);
  return out;
}

}  // namespace

const char* output_format_name(OutputFormat format) {
  switch (format) {
    case OutputFormat::table: return "table";
    case OutputFormat::csv: return "csv";
    case OutputFormat::json: return "json";
  }
  return "?";
}

OutputFormat output_format_from_name(std::string_view name) {
  if (name == "table") return OutputFormat::table;
  if (name == "csv") return OutputFormat::csv;
  if (name == "json") return OutputFormat::json;
  throw std::invalid_argument("unknown output format '" + std::string(name) + "' (allowed: table, csv, json)");
}

std::string format_rows(const Table& table, OutputFormat format) {
  check_shape(table);
  switch (format) {
    case OutputFormat::table: return format_table(table);
    case OutputFormat::csv: return format_csv(table);
    case OutputFormat::json: return format_json(table);
  }
  throw std::invalid_argument("format_rows: bad format");
}

std::string format_rows(const Table& table, std::string_view format) {
  return format_rows(table, output_format_from_name(format));
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto u = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (u < 0x20) {
          char esc[8];
          std::snprintf(esc, sizeof esc, "\\u%04x", u);
          out += esc;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

std::string format_number(double value) { return std::isfinite(value) ? double_text(value, 0) : "null"; }

std::string axes_json(const std::vector<std::pair<std::string, AxisValue>>& axes) {
  std::string out = "{";
  for (std::size_t i = 0; i < axes.size(); ++i) {
    if (i) out += ',';
    out += json_string(axes[i].first);
    out += ':';
    const AxisValue& v = axes[i].second;
    if (const double* x = std::get_if<double>(&v))
      out += format_number(*x);
    else if (const bool* flag = std::get_if<bool>(&v))
      out += *flag ? "true" : "false";
    else
      out += json_string(std::get<std::string>(v));
  }
  return out + "}";
}

Table to_table(const std::vector<Fig2Row>& rows) {
  Table t{{"density_ratio", "q_inf", "q_inf_stderr", "runs"}, {}};
  const std::vector<std::size_t>& plateau = plateau_observables();
  for (std::size_t k = 1; k < plateau.size(); ++k) {
    const std::string base(kObservables[plateau[k]].plateau);
    t.columns.push_back(base);
    t.columns.push_back(base + "_stderr");
  }
  for (const auto& r : rows) {
    std::vector<Cell> row = {r.density_ratio, r.q_inf, r.q_inf_stderr, r.runs};
    for (std::size_t k = 0; k + 1 < plateau.size(); ++k) {
      row.emplace_back(k < r.mean.size() ? r.mean[k] : kNull);
      row.emplace_back(k < r.standard_error.size() ? r.standard_error[k] : kNull);
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

Table to_table(const std::vector<StatusRow>& rows) {
  Table t{{"key", "density_ratio", "replica", "status", "step", "total_steps", "time", "duration", "progress",
           "particle_steps_per_s", "q_inf", "q_inf_stderr", "error"},
          {}};
  for (const auto& r : rows) {
    const double progress = r.total_steps > 0 ? static_cast<double>(r.step) / static_cast<double>(r.total_steps) : kNull;
    t.rows.push_back({r.key, r.density_ratio, r.replica, std::string(run_status_name(r.status)), r.step, r.total_steps,
                      r.time, r.duration, progress, r.particle_steps_per_s, r.q_inf, r.q_inf_stderr,
                      r.error.empty() ? Cell{} : Cell{r.error}});
  }
  return t;
}

}  // namespace segwave::db
