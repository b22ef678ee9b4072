// The one table of the run parameters: for every member of SimulationParams its canonical key,
// its member, unit, allowed range (as data) and a doc line. It drives validate(), the canonical
// text and hash (params.cpp), and, in study/, the sweep-file keys, their help and the parameter
// tables of docs/sweep-files.md (docs/architecture.md, "Where to add a parameter").
#pragma once

#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "params.h"

namespace segwave {

// A member of SimulationParams, by a function that returns a reference to it.
using ParamField = std::variant<double& (*)(SimulationParams&), int& (*)(SimulationParams&),
                                int64_t& (*)(SimulationParams&), uint64_t& (*)(SimulationParams&),
                                bool& (*)(SimulationParams&), Integrator& (*)(SimulationParams&),
                                WallFriction& (*)(SimulationParams&)>;

enum class ParamType { real, int32, int64, uint64, boolean, name };

// One end of an allowed interval: a number, or the value of another (real) parameter.
struct ParamBound {
  enum Kind : uint8_t { none, inclusive, exclusive };
  Kind kind = none;
  double value = 0;
  const char* param = nullptr;  // canonical key whose value is the bound ("drum.length"), or null
};
// The allowed values of a number (a real parameter must also be finite), with a remark on a
// special value, printed in parentheses after the range ("0 = 0.1 * smallest diameter").
struct ParamRange {
  ParamBound lower, upper;
  const char* note = nullptr;
};

struct ParamSpec {
  const char* key;    // canonical key, "drum.radius"
  ParamField field;   // the member it names
  const char* unit;   // "m", "rad/s"; "" for a pure number
  ParamRange range;   // numbers only; booleans and names take any of their values
  const char* doc;    // one line: what it is
  // A rule beyond the range that validate() checks after every range, between parameters (for
  // help and docs only: "< drum.radius and < drum.length / 2").
  const char* also = nullptr;
  // The range holds only where this is true (numerics.steps_per_contact: where dt == 0); null: always.
  bool (*checked_if)(const SimulationParams&) = nullptr;
  bool in_text = true;  // part of the canonical text and the run key (false: numerics.threads)
};

// Every run parameter, in the order validate() checks them and the canonical text's parser
// reports a missing key (the text itself is sorted by key).
std::span<const ParamSpec> param_table();
// The entry of a canonical key, or null.
const ParamSpec* find_param(std::string_view key);
ParamType param_type(const ParamSpec& spec);
// The allowed names of a name-valued parameter ("velocity_verlet", ...) and what a name is
// ("integrator", "wall friction law"); empty and "" for the other types.
std::vector<std::string> param_names(const ParamSpec& spec);
const char* param_name_kind(const ParamSpec& spec);

// The value as the canonical text writes it (17 significant digits for a real).
std::string param_text(const ParamSpec& spec, const SimulationParams& p);
// The value for a message: a real as its shortest exact text (0.003, not 0.0030000000000000001).
std::string param_shown(const ParamSpec& spec, const SimulationParams& p);
// Parses a canonical value text into the member. Throws std::invalid_argument
// "key = text: not a number" (not an integer, out of range, not true or false, an unknown name).
void set_param_text(const ParamSpec& spec, SimulationParams& p, const std::string& text);

// A value handed over by a caller that holds it typed (a sweep file, an axis): a real takes a
// double or an int64; an integer an int64 or an integral double that fits; a flag a bool; a
// name one of its names. Throws std::invalid_argument on anything else.
using ParamValue = std::variant<double, int64_t, bool, std::string>;
void set_param(const ParamSpec& spec, SimulationParams& p, const ParamValue& value);

// The allowed values without "must be", the unit or the note: "> 0", "in (0, drum.length]",
// "in [1, 1000]", with `also` after a comma; "true or false"; "\"spring\" or \"viscous\"".
std::string param_range_text(const ParamSpec& spec);
// What validate() says of a value out of range: "must be >= 0 [s] (0 = t_c,min / steps_per_contact)".
std::string param_must_be(const ParamSpec& spec);

// A parameter out of its range: the canonical key, the value as shown and what is allowed, as
// data, so that a caller (the sweep loader) can name the key its way and place it.
// what() is "key = value: allowed".
class ParamError : public std::invalid_argument {
 public:
  ParamError(std::string key, std::string value, std::string allowed);
  const std::string& key() const noexcept { return key_; }
  const std::string& value() const noexcept { return value_; }
  const std::string& allowed() const noexcept { return allowed_; }

 private:
  std::string key_, value_, allowed_;
};

// Throws ParamError where the entry's value is outside its range.
void check_param(const ParamSpec& spec, const SimulationParams& p);
// Every entry's range, then the rules between parameters (a diameter below drum.radius and
// drum.length / 2). Throws ParamError naming the first parameter out of range.
void validate(const SimulationParams& p);

}  // namespace segwave
