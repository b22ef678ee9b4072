#include "param_table.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <type_traits>

#include "number_text.h"

namespace segwave {

namespace {

// Ranges, written as data: gt(0) is "> 0", range(gt(0), le(1)) is "in (0, 1]".
constexpr ParamBound gt(double v) { return {ParamBound::exclusive, v, nullptr}; }
constexpr ParamBound ge(double v) { return {ParamBound::inclusive, v, nullptr}; }
constexpr ParamBound lt(double v) { return {ParamBound::exclusive, v, nullptr}; }
constexpr ParamBound le(double v) { return {ParamBound::inclusive, v, nullptr}; }
constexpr ParamBound le(const char* param) { return {ParamBound::inclusive, 0, param}; }
constexpr ParamRange range(ParamBound lower, ParamBound upper = {}, const char* note = nullptr) {
  return {lower, upper, note};
}
constexpr ParamRange any() { return {}; }

bool dt_from_steps_per_contact(const SimulationParams& p) { return !(p.numerics.dt > 0.0); }

}  // namespace

// The member a key names, as a function: MEMBER(drum.radius) is p.drum.radius.
#define MEMBER(path) +[](SimulationParams & p) -> auto& { return p.path; }

// The table. Order: the order of the checks and of the parser's "missing key"; the canonical text
// is sorted by key, so the order never changes a run key. A new parameter: one entry here, its
// member in params.h (docs/architecture.md, "Where to add a parameter").
const ParamSpec kParams[] = {
    {"drum.radius", MEMBER(drum.radius), "m", range(gt(0)), "inner radius of the mantle"},
    {"drum.length", MEMBER(drum.length), "m", range(gt(0)),
     "distance between the end caps (at z = -length/2, +length/2)"},
    {"drum.omega", MEMBER(drum.omega), "rad/s", range(ge(-1000), le(1000)),
     "rotation rate about +z, switched on at t = 0"},
    {"drum.gravity", MEMBER(drum.gravity), "m/s^2", range(ge(0)), "acceleration along -y"},
    {"contact.k_n", MEMBER(contact.k_n), "N/m", range(gt(0)), "normal stiffness (before numerics.stiffness_scale)"},
    {"contact.restitution_pp", MEMBER(contact.restitution_pp), "", range(gt(0), le(1)),
     "particle-particle coefficient of restitution"},
    {"contact.restitution_pw", MEMBER(contact.restitution_pw), "", range(gt(0), le(1)),
     "particle-wall coefficient of restitution"},
    {"contact.mu_pp", MEMBER(contact.mu_pp), "", range(ge(0)), "Coulomb coefficient, particle-particle"},
    {"contact.mu_pw", MEMBER(contact.mu_pw), "", range(ge(0)), "Coulomb coefficient, particle-wall"},
    {"contact.k_s_ratio", MEMBER(contact.k_s_ratio), "", range(gt(0)),
     "wall tangential spring k_s = k_s_ratio * k_n (default 2/7)"},
    {"contact.gamma_s_ratio", MEMBER(contact.gamma_s_ratio), "", range(ge(0)),
     "particle-particle gamma_s = gamma_s_ratio * gamma_n"},
    {"contact.clip_attraction", MEMBER(contact.clip_attraction), "", any(),
     "true: the normal force never pulls (false: the seed's formula)"},
    {"contact.wall_friction", MEMBER(contact.wall_friction), "", any(),
     "particle-wall tangential law: the seed's static-friction spring, or the viscous law of the pairs"},
    {"contact.rotation", MEMBER(contact.rotation), "", any(), "particles rotate (false: no torques)"},
    {"numerics.dt", MEMBER(numerics.dt), "s", range(ge(0), {}, "0 = t_c,min / steps_per_contact"), "time step"},
    {"numerics.steps_per_contact", MEMBER(numerics.steps_per_contact), "", range(ge(1)),
     "steps per shortest contact time (when dt = 0)", nullptr, dt_from_steps_per_contact},
    {"numerics.stiffness_scale", MEMBER(numerics.stiffness_scale), "", range(gt(0)),
     "multiplies contact.k_n (and so k_s)"},
    {"numerics.integrator", MEMBER(numerics.integrator), "", any(), "time integration (docs/physics.md)"},
    {"numerics.skin", MEMBER(numerics.skin), "m", range(ge(0), {}, "0 = 0.1 * smallest diameter"),
     "Verlet-list skin"},
    {"numerics.allow_unstable_dt", MEMBER(numerics.allow_unstable_dt), "", any(),
     "run even if dt exceeds a stability limit"},
    {"numerics.blowup_overlap_fraction", MEMBER(numerics.blowup_overlap_fraction), "", range(gt(0), le(1)),
     "overlap / smaller radius that stops a run as blown up"},
    {"numerics.threads", MEMBER(numerics.threads), "", range(ge(0), le(1024), "0 = OpenMP default"),
     "OpenMP threads (never changes results)", nullptr, nullptr, /*in_text=*/false},
    {"scene.small.diameter", MEMBER(scene.species[kSmall].diameter), "m", range(gt(0)), "small species",
     "< drum.radius and < drum.length / 2"},
    {"scene.small.density", MEMBER(scene.species[kSmall].density), "kg/m^3", range(gt(0)), "small species"},
    {"scene.large.diameter", MEMBER(scene.species[kLarge].diameter), "m", range(gt(0)), "large species",
     "< drum.radius and < drum.length / 2"},
    {"scene.large.density", MEMBER(scene.species[kLarge].density), "kg/m^3", range(gt(0)), "large species"},
    {"scene.n_small", MEMBER(scene.n_small), "particles", range(ge(0)),
     "with n_large, when both > 0: the counts as given"},
    {"scene.n_large", MEMBER(scene.n_large), "particles", range(ge(0)), "see n_small"},
    {"scene.n_total", MEMBER(scene.n_total), "particles", range(ge(0), {}, "0 = counts from fill_fraction"),
     "split at equal bed volumes of the two species"},
    {"scene.fill_fraction", MEMBER(scene.fill_fraction), "", range(gt(0), lt(1)),
     "drum volume share of the settled bed (when the counts are 0)"},
    {"scene.solid_fraction", MEMBER(scene.solid_fraction), "", range(gt(0), le(0.74)),
     "assumed solid fraction of the settled bed"},
    {"scene.seed", MEMBER(scene.seed), "", range(ge(0)), "placement jitter"},
    {"scene.settle_speed_fraction", MEMBER(scene.settle_speed_fraction), "",
     range(gt(0), {}, "a fraction of sqrt(g d_small)"), "settling ends below this rms speed"},
    {"scene.settle_max_time", MEMBER(scene.settle_max_time), "s", range(gt(0)),
     "settling fails after this simulated time"},
    {"observe.sample_interval", MEMBER(observe.sample_interval), "s", range(gt(0)),
     "simulated time between recorded samples"},
    {"observe.segregation.slice_width", MEMBER(observe.segregation.slice_width), "m",
     range(gt(0), le("drum.length")), "axial slice width for q(t, z)"},
    {"observe.segregation.rings", MEMBER(observe.segregation.rings), "", range(ge(1), le(1000)),
     "concentric rings of width R / rings in each slice"},
    {"observe.segregation.min_species_count", MEMBER(observe.segregation.min_species_count), "particles",
     range(ge(1)), "a slice with fewer of either species reads q = 0"},
    {"observe.segregation.shuffles", MEMBER(observe.segregation.shuffles), "", range(ge(2), le(10000)),
     "random relabellings per slice for the noise floor q_floor"},
    {"observe.front.threshold", MEMBER(observe.front.threshold), "", range(gt(0), lt(1)),
     "q above which a slice belonged to schema 1's front (front_v1)"},
    {"observe.front.penetration_fraction", MEMBER(observe.front.penetration_fraction), "", range(gt(0), lt(1)),
     "large share of the particle volume that counts as penetrated"},
    {"observe.front.margin", MEMBER(observe.front.margin), "floor spreads", range(ge(0)),
     "a wave slice's q exceeds q_floor by this many floor spreads"},
    {"observe.front.min_excess", MEMBER(observe.front.min_excess), "", range(ge(0), lt(1)),
     "... and its q_excess reaches this"},
};

#undef MEMBER

namespace {

template <class F>
decltype(auto) with_member(const ParamSpec& spec, SimulationParams& p, F&& f) {
  return std::visit([&](auto ref) -> decltype(auto) { return f(ref(p)); }, spec.field);
}
// Reading only: the accessors take a mutable struct.
template <class F>
decltype(auto) with_member(const ParamSpec& spec, const SimulationParams& p, F&& f) {
  return with_member(spec, const_cast<SimulationParams&>(p), [&](const auto& v) -> decltype(auto) { return f(v); });
}

// Shortest text that reads back to the same double.
std::string shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// A value as quoted in a message: at most 60 characters, control and non-ASCII bytes as '?'
// (a damaged file may hold anything, also megabytes on one line).
std::string quoted(const std::string& text) {
  std::string out = text.substr(0, 60);
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  return text.size() > 60 ? out + "..." : out;
}

template <class E>
struct Names;
template <>
struct Names<Integrator> {
  static constexpr const char* kind = "integrator";
  static std::vector<std::string> all() {
    std::vector<std::string> out;
    for (Integrator id : all_integrators()) out.emplace_back(integrator_name(id));
    return out;
  }
  static const char* name(Integrator v) { return integrator_name(v); }
  static Integrator parse(const std::string& s) { return integrator_from_name(s); }
};
template <>
struct Names<WallFriction> {
  static constexpr const char* kind = "wall friction law";
  static std::vector<std::string> all() {
    std::vector<std::string> out;
    for (WallFriction id : all_wall_frictions()) out.emplace_back(wall_friction_name(id));
    return out;
  }
  static const char* name(WallFriction v) { return wall_friction_name(v); }
  static WallFriction parse(const std::string& s) { return wall_friction_from_name(s); }
};
template <class T>
constexpr bool is_name_v = std::is_enum_v<T>;

template <class Int>
void int_from_text(const std::string& key, const std::string& text, Int& v) {
  std::size_t used = 0;
  long long x = 0;
  unsigned long long ux = 0;
  // Digits only after an optional sign (stoull would take "-1" for 2^64 - 1, and both skip
  // leading blanks); the value must fit the field (a cast would wrap 4294967297 to 1).
  const bool plain = !text.empty() && (std::isdigit(static_cast<unsigned char>(text[0])) ||
                                       (text[0] == '-' && !std::is_unsigned_v<Int>));
  try {
    if (plain) {
      if constexpr (std::is_unsigned_v<Int>) ux = std::stoull(text, &used);
      else x = std::stoll(text, &used);
    }
  } catch (const std::exception&) {
    used = 0;
  }
  if (!plain || used != text.size()) throw std::invalid_argument(key + " = " + quoted(text) + ": not an integer");
  const bool fits = std::is_unsigned_v<Int> ? ux <= std::numeric_limits<Int>::max()
                                            : x >= static_cast<long long>(std::numeric_limits<Int>::min()) &&
                                                  x <= static_cast<long long>(std::numeric_limits<Int>::max());
  if (!fits)
    throw std::invalid_argument(key + " = " + quoted(text) + ": out of range (" +
                                std::to_string(std::numeric_limits<Int>::min()) + " to " +
                                std::to_string(std::numeric_limits<Int>::max()) + ")");
  if constexpr (std::is_unsigned_v<Int>) v = static_cast<Int>(ux);
  else v = static_cast<Int>(x);
}

// The value of the member as a double, for the range check and a bound (0 for a flag or a name).
double as_number(const ParamSpec& spec, const SimulationParams& p) {
  return with_member(spec, p, [](const auto& v) -> double {
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) return static_cast<double>(v);
    else return 0.0;
  });
}

std::string bound_text(const ParamSpec& spec, const ParamBound& b) {
  if (b.param) return b.param;
  const ParamType t = param_type(spec);
  if (t != ParamType::real) return std::to_string(static_cast<int64_t>(b.value));
  return shortest(b.value);
}

std::string or_list(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i)
    out += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + ("\"" + names[i] + "\"");
  return out;
}

}  // namespace

std::span<const ParamSpec> param_table() { return kParams; }

const ParamSpec* find_param(std::string_view key) {
  for (const ParamSpec& s : kParams)
    if (key == s.key) return &s;
  return nullptr;
}

ParamType param_type(const ParamSpec& spec) {
  return std::visit(
      [](auto ref) {
        using T = std::remove_reference_t<decltype(ref(std::declval<SimulationParams&>()))>;
        if constexpr (std::is_same_v<T, double>) return ParamType::real;
        else if constexpr (std::is_same_v<T, int>) return ParamType::int32;
        else if constexpr (std::is_same_v<T, int64_t>) return ParamType::int64;
        else if constexpr (std::is_same_v<T, uint64_t>) return ParamType::uint64;
        else if constexpr (std::is_same_v<T, bool>) return ParamType::boolean;
        else return ParamType::name;
      },
      spec.field);
}

std::vector<std::string> param_names(const ParamSpec& spec) {
  return std::visit(
      [](auto ref) -> std::vector<std::string> {
        using T = std::remove_reference_t<decltype(ref(std::declval<SimulationParams&>()))>;
        if constexpr (is_name_v<T>) return Names<T>::all();
        else return {};
      },
      spec.field);
}

const char* param_name_kind(const ParamSpec& spec) {
  return std::visit(
      [](auto ref) -> const char* {
        using T = std::remove_reference_t<decltype(ref(std::declval<SimulationParams&>()))>;
        if constexpr (is_name_v<T>) return Names<T>::kind;
        else return "";
      },
      spec.field);
}

std::string param_text(const ParamSpec& spec, const SimulationParams& p) {
  return with_member(spec, p, [](const auto& v) -> std::string {
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_same_v<T, double>) return text17(v);
    else if constexpr (std::is_same_v<T, bool>) return v ? "true" : "false";
    else if constexpr (is_name_v<T>) return Names<T>::name(v);
    else return std::to_string(v);
  });
}

std::string param_shown(const ParamSpec& spec, const SimulationParams& p) {
  if (param_type(spec) == ParamType::real) return shortest(as_number(spec, p));
  return param_text(spec, p);
}

void set_param_text(const ParamSpec& spec, SimulationParams& p, const std::string& text) {
  const std::string key = spec.key;
  with_member(spec, p, [&](auto& v) {
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_same_v<T, double>) {
      std::size_t used = 0;
      try {
        v = std::stod(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (text.empty() || used != text.size())
        throw std::invalid_argument(key + " = " + quoted(text) + ": not a number");
    } else if constexpr (std::is_same_v<T, bool>) {
      if (text != "true" && text != "false")
        throw std::invalid_argument(key + " = " + quoted(text) + ": not true or false");
      v = text == "true";
    } else if constexpr (is_name_v<T>) {
      v = Names<T>::parse(quoted(text));  // a long or binary value is quoted cut short; it matches no name
    } else {
      int_from_text(key, text, v);
    }
  });
}

void set_param(const ParamSpec& spec, SimulationParams& p, const ParamValue& value) {
  const auto wrong = [&] { return std::invalid_argument(std::string(spec.key) + ": a value of another type"); };
  with_member(spec, p, [&](auto& v) {
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::is_same_v<T, double>) {
      if (const double* x = std::get_if<double>(&value)) v = *x;
      else if (const int64_t* i = std::get_if<int64_t>(&value)) v = static_cast<double>(*i);
      else throw wrong();
    } else if constexpr (std::is_same_v<T, bool>) {
      if (const bool* b = std::get_if<bool>(&value)) v = *b;
      else throw wrong();
    } else if constexpr (is_name_v<T>) {
      if (const std::string* s = std::get_if<std::string>(&value)) v = Names<T>::parse(*s);
      else throw wrong();
    } else {
      int64_t i = 0;
      if (const int64_t* x = std::get_if<int64_t>(&value)) {
        i = *x;
      } else if (const double* d = std::get_if<double>(&value); d && *d == std::floor(*d) && std::abs(*d) <= 9.0e15) {
        i = static_cast<int64_t>(*d);
      } else {
        throw wrong();
      }
      bool fits = i >= 0;
      if constexpr (std::is_signed_v<T>)
        fits = i >= static_cast<int64_t>(std::numeric_limits<T>::min()) &&
               i <= static_cast<int64_t>(std::numeric_limits<T>::max());
      if (!fits) throw std::invalid_argument(std::string(spec.key) + " = " + std::to_string(i) + ": out of range");
      v = static_cast<T>(i);
    }
  });
}

std::string param_range_text(const ParamSpec& spec) {
  const ParamType t = param_type(spec);
  if (t == ParamType::boolean) return "true or false";
  if (t == ParamType::name) return or_list(param_names(spec));
  const ParamBound &lo = spec.range.lower, &hi = spec.range.upper;
  std::string out;
  if (lo.kind != ParamBound::none && hi.kind != ParamBound::none)
    out = std::string("in ") + (lo.kind == ParamBound::exclusive ? "(" : "[") + bound_text(spec, lo) + ", " +
          bound_text(spec, hi) + (hi.kind == ParamBound::exclusive ? ")" : "]");
  else if (lo.kind != ParamBound::none)
    out = (lo.kind == ParamBound::exclusive ? "> " : ">= ") + bound_text(spec, lo);
  else if (hi.kind != ParamBound::none)
    out = (hi.kind == ParamBound::exclusive ? "< " : "<= ") + bound_text(spec, hi);
  if (spec.also) out += std::string(out.empty() ? "" : ", ") + spec.also;
  return out;
}

std::string param_must_be(const ParamSpec& spec) {
  ParamSpec range_only = spec;
  range_only.also = nullptr;  // checked and told apart, after every range
  std::string out = "must be " + param_range_text(range_only);
  if (*spec.unit) out += std::string(" [") + spec.unit + "]";
  if (spec.range.note) out += std::string(" (") + spec.range.note + ")";
  return out;
}

ParamError::ParamError(std::string key, std::string value, std::string allowed)
    : std::invalid_argument(key + " = " + value + ": " + allowed),
      key_(std::move(key)),
      value_(std::move(value)),
      allowed_(std::move(allowed)) {}

void check_param(const ParamSpec& spec, const SimulationParams& p) {
  const ParamType t = param_type(spec);
  if (t == ParamType::boolean || t == ParamType::name) return;
  if (spec.checked_if && !spec.checked_if(p)) return;
  const double v = as_number(spec, p);
  const auto bound = [&](const ParamBound& b) { return b.param ? as_number(*find_param(b.param), p) : b.value; };
  const ParamBound &lo = spec.range.lower, &hi = spec.range.upper;
  bool ok = t != ParamType::real || std::isfinite(v);
  if (lo.kind == ParamBound::inclusive) ok = ok && v >= bound(lo);
  if (lo.kind == ParamBound::exclusive) ok = ok && v > bound(lo);
  if (hi.kind == ParamBound::inclusive) ok = ok && v <= bound(hi);
  if (hi.kind == ParamBound::exclusive) ok = ok && v < bound(hi);
  if (!ok) throw ParamError(spec.key, param_shown(spec, p), param_must_be(spec));
  // The canonical text's parser (std::stod) refuses a subnormal number, so a run with one could
  // not read its own params.txt.
  if (t == ParamType::real && v != 0.0 && !std::isnormal(v))
    throw ParamError(spec.key, param_shown(spec, p),
                     param_must_be(spec) + ", and not subnormal (0 < |value| < 2.2250738585072014e-308)");
}

void validate(const SimulationParams& p) {
  for (const ParamSpec& spec : kParams) check_param(spec, p);
  // The rules between parameters that one range does not say (the entries' `also`).
  for (const char* key : {"scene.small.diameter", "scene.large.diameter"}) {
    const ParamSpec& spec = *find_param(key);
    const double d = as_number(spec, p);
    if (!(d < p.drum.radius && d < 0.5 * p.drum.length))
      throw ParamError(key, param_shown(spec, p), "must be smaller than drum.radius and drum.length / 2");
  }
}

}  // namespace segwave
