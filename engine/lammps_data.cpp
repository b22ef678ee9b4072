#include "lammps_data.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace segwave {

namespace {

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

// Reorders every non-empty column of `a` into ascending id; throws on a duplicate id.
void sort_by_id(LammpsAtoms& a, const std::string& path) {
  std::vector<std::size_t> order(a.id.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return a.id[x] < a.id[y]; });
  for (std::size_t k = 1; k < order.size(); ++k)
    if (a.id[order[k]] == a.id[order[k - 1]])
      throw std::runtime_error(path + ": atom id " + std::to_string(a.id[order[k]]) + " appears twice");
  const auto apply = [&](auto& v) {
    if (v.empty()) return;
    auto copy = v;
    for (std::size_t k = 0; k < order.size(); ++k) v[k] = copy[order[k]];
  };
  apply(a.id);
  apply(a.type);
  apply(a.position);
  apply(a.radius);
  apply(a.density);
  apply(a.mass);
  apply(a.velocity);
  apply(a.omega);
}

}  // namespace

LammpsAtoms read_lammps_data_atoms(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open LAMMPS data file");
  struct Atom {
    int type;
    double diameter, density;
    Vec3 x, v = Vec3::Zero(), w = Vec3::Zero();
  };
  std::map<int64_t, Atom> atoms;
  std::string line, section;
  int64_t expected = -1;
  int lineno = 0;
  bool velocities = false;
  const auto fail = [&](const std::string& what) {
    throw std::runtime_error(path + ":" + std::to_string(lineno) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    const std::string body = trim(hash == std::string::npos ? line : line.substr(0, hash));
    if (lineno == 1 || body.empty()) continue;
    if (body.find("atoms") != std::string::npos && section.empty()) {
      std::istringstream ss(body);
      ss >> expected;
      continue;
    }
    if (body == "Atoms" || body.rfind("Atoms ", 0) == 0) { section = "Atoms"; continue; }
    if (body == "Velocities") { section = "Velocities"; velocities = true; continue; }
    if (std::isalpha(static_cast<unsigned char>(body[0]))) { section = "other"; continue; }
    std::istringstream ss(body);
    if (section == "Atoms") {
      int64_t id;
      Atom a;
      if (!(ss >> id >> a.type >> a.diameter >> a.density >> a.x[0] >> a.x[1] >> a.x[2]))
        fail("expected 'id type diameter density x y z' (atom_style sphere)");
      atoms[id] = a;
    } else if (section == "Velocities") {
      int64_t id;
      Vec3 v, w;
      if (!(ss >> id >> v[0] >> v[1] >> v[2] >> w[0] >> w[1] >> w[2])) fail("expected 'id vx vy vz wx wy wz'");
      auto it = atoms.find(id);
      if (it == atoms.end()) fail("velocity for unknown atom id " + std::to_string(id));
      it->second.v = v;
      it->second.w = w;
    }
  }
  if (atoms.empty()) throw std::runtime_error(path + ": no Atoms section found");
  if (expected >= 0 && static_cast<int64_t>(atoms.size()) != expected)
    throw std::runtime_error(path + ": header says " + std::to_string(expected) + " atoms, found " +
                             std::to_string(atoms.size()));
  LammpsAtoms out;
  for (const auto& [id, a] : atoms) {
    out.id.push_back(id);
    out.type.push_back(a.type);
    out.position.push_back(a.x);
    out.radius.push_back(0.5 * a.diameter);
    out.density.push_back(a.density);
    if (velocities) {
      out.velocity.push_back(a.v);
      out.omega.push_back(a.w);
    }
  }
  return out;
}

LammpsAtoms read_lammps_dump(const std::string& path, std::optional<int64_t> timestep) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open LAMMPS dump file");
  std::string line;
  int lineno = 0;
  const auto fail = [&](const std::string& what) {
    throw std::runtime_error(path + ":" + std::to_string(lineno) + ": " + what);
  };
  const auto next = [&](const char* what) {
    if (!std::getline(in, line)) fail(std::string("the file ends where ") + what + " was expected");
    ++lineno;
    return trim(line);
  };
  std::optional<LammpsAtoms> chosen;
  std::vector<int64_t> seen;
  while (std::getline(in, line)) {
    ++lineno;
    if (trim(line).empty()) continue;
    if (trim(line) != "ITEM: TIMESTEP") fail("expected 'ITEM: TIMESTEP' (a LAMMPS text dump), found '" + trim(line) + "'");
    LammpsAtoms frame;
    {
      std::istringstream ss(next("the timestep"));
      if (!(ss >> frame.timestep)) fail("the timestep is not an integer");
    }
    seen.push_back(frame.timestep);
    if (next("ITEM: NUMBER OF ATOMS") != "ITEM: NUMBER OF ATOMS") fail("expected 'ITEM: NUMBER OF ATOMS'");
    int64_t n = 0;
    {
      std::istringstream ss(next("the number of atoms"));
      if (!(ss >> n) || n < 0) fail("the number of atoms is not a non-negative integer");
    }
    if (next("ITEM: BOX BOUNDS").rfind("ITEM: BOX BOUNDS", 0) != 0) fail("expected 'ITEM: BOX BOUNDS ...'");
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      std::istringstream ss(next("a box bound"));
      if (!(ss >> lo[a] >> hi[a])) fail("expected 'lo hi' of the box");
    }
    const std::string header = next("ITEM: ATOMS");
    if (header.rfind("ITEM: ATOMS", 0) != 0) fail("expected 'ITEM: ATOMS id type x y z ...'");
    std::vector<std::string> columns;
    {
      std::istringstream ss(header.substr(11));
      std::string c;
      while (ss >> c) columns.push_back(c);
    }
    const auto column = [&](std::initializer_list<const char*> names) -> int {
      for (const char* name : names)
        for (std::size_t k = 0; k < columns.size(); ++k)
          if (columns[k] == name) return static_cast<int>(k);
      return -1;
    };
    const int c_id = column({"id"}), c_type = column({"type"});
    int c_x[3] = {column({"x", "xu"}), column({"y", "yu"}), column({"z", "zu"})};
    int c_s[3] = {column({"xs", "xsu"}), column({"ys", "ysu"}), column({"zs", "zsu"})};
    const int c_radius = column({"radius"}), c_diameter = column({"diameter"}), c_mass = column({"mass"});
    const int c_v[3] = {column({"vx"}), column({"vy"}), column({"vz"})};
    const int c_w[3] = {column({"omegax"}), column({"omegay"}), column({"omegaz"})};
    if (c_id < 0 || c_type < 0) fail("the ATOMS columns need id and type (found: " + header.substr(11) + ")");
    for (int a = 0; a < 3; ++a)
      if (c_x[a] < 0 && c_s[a] < 0) fail("the ATOMS columns need x y z (or xu yu zu, or xs ys zs)");
    const bool has_v = c_v[0] >= 0 && c_v[1] >= 0 && c_v[2] >= 0;
    const bool has_w = c_w[0] >= 0 && c_w[1] >= 0 && c_w[2] >= 0;
    const bool wanted = !timestep || *timestep == frame.timestep;
    std::vector<double> value(columns.size());
    for (int64_t i = 0; i < n; ++i) {
      const std::string row = next("an atom line");
      if (!wanted) continue;
      std::istringstream ss(row);
      for (std::size_t k = 0; k < columns.size(); ++k)
        if (!(ss >> value[k])) fail("expected " + std::to_string(columns.size()) + " numbers (" + header.substr(12) + ")");
      frame.id.push_back(static_cast<int64_t>(value[c_id]));
      frame.type.push_back(static_cast<int>(value[c_type]));
      Vec3 x;
      for (int a = 0; a < 3; ++a) x[a] = c_x[a] >= 0 ? value[c_x[a]] : lo[a] + value[c_s[a]] * (hi[a] - lo[a]);
      frame.position.push_back(x);
      if (c_radius >= 0) frame.radius.push_back(value[c_radius]);
      else if (c_diameter >= 0) frame.radius.push_back(0.5 * value[c_diameter]);
      if (c_mass >= 0) frame.mass.push_back(value[c_mass]);
      if (has_v) frame.velocity.push_back(Vec3(value[c_v[0]], value[c_v[1]], value[c_v[2]]));
      if (has_w) frame.omega.push_back(Vec3(value[c_w[0]], value[c_w[1]], value[c_w[2]]));
    }
    if (wanted) chosen = std::move(frame);
  }
  if (seen.empty()) throw std::runtime_error(path + ": empty file: no dump frame found");
  if (!chosen) {
    std::string list;
    for (std::size_t k = 0; k < seen.size() && k < 10; ++k) list += (k ? ", " : "") + std::to_string(seen[k]);
    throw std::runtime_error(path + ": no frame of timestep " + std::to_string(*timestep) + " (frames: " + list +
                             (seen.size() > 10 ? ", ..." : "") + ")");
  }
  sort_by_id(*chosen, path);
  return *chosen;
}

SimulationState read_lammps_data(const std::string& path, const SimulationParams& params) {
  const LammpsAtoms atoms = read_lammps_data_atoms(path);
  std::map<int, std::pair<double, double>> types;  // type -> (diameter, density)
  for (std::size_t i = 0; i < atoms.id.size(); ++i) {
    const double diameter = 2.0 * atoms.radius[i];
    auto [it, fresh] = types.emplace(atoms.type[i], std::make_pair(diameter, atoms.density[i]));
    if (!fresh && (it->second.first != diameter || it->second.second != atoms.density[i]))
      throw std::runtime_error(path + ": atom type " + std::to_string(atoms.type[i]) +
                               " has more than one diameter or density; segwave needs one per species");
  }
  if (types.size() != 2) throw std::runtime_error(path + ": expected exactly 2 atom types, found " +
                                                  std::to_string(types.size()));
  const int t_small = types.begin()->second.first <= std::next(types.begin())->second.first
                          ? types.begin()->first : std::next(types.begin())->first;
  SimulationState s;
  s.params = params;
  for (const auto& [type, dd] : types) {
    const int sp = type == t_small ? kSmall : kLarge;
    s.params.scene.species[sp] = {dd.first, dd.second};
  }
  for (std::size_t i = 0; i < atoms.id.size(); ++i) {
    s.id.push_back(static_cast<int32_t>(s.id.size()));
    s.species.push_back(atoms.type[i] == t_small ? kSmall : kLarge);
    s.radius.push_back(atoms.radius[i]);
    s.position.push_back(atoms.position[i]);
    s.velocity.push_back(atoms.velocity.empty() ? Vec3::Zero() : atoms.velocity[i]);
    s.omega.push_back(atoms.omega.empty() ? Vec3::Zero() : atoms.omega[i]);
  }
  int64_t n_small = std::count(s.species.begin(), s.species.end(), kSmall);
  s.params.scene.n_small = n_small;
  s.params.scene.n_large = static_cast<int64_t>(s.size()) - n_small;
  s.params.scene.n_total = 0;
  for (auto& w : s.wall_spring) w.assign(s.size(), Vec3::Zero());
  return s;
}

}  // namespace segwave
