#include "lammps_data.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace segwave {

namespace {
struct Atom {
  int64_t id;
  int type;
  double diameter, density;
  Vec3 x, v = Vec3::Zero(), w = Vec3::Zero();
};

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}
}  // namespace

SimulationState read_lammps_data(const std::string& path, const SimulationParams& params) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open LAMMPS data file");
  std::map<int64_t, Atom> atoms;
  std::string line, section;
  int64_t expected = -1;
  int lineno = 0;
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
    if (body == "Velocities") { section = "Velocities"; continue; }
    if (std::isalpha(static_cast<unsigned char>(body[0]))) { section = "other"; continue; }
    std::istringstream ss(body);
    if (section == "Atoms") {
      Atom a;
      if (!(ss >> a.id >> a.type >> a.diameter >> a.density >> a.x[0] >> a.x[1] >> a.x[2]))
        fail("expected 'id type diameter density x y z' (atom_style sphere)");
      atoms[a.id] = a;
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
  std::map<int, std::pair<double, double>> types;  // type -> (diameter, density)
  for (const auto& [id, a] : atoms) {
    auto [it, fresh] = types.emplace(a.type, std::make_pair(a.diameter, a.density));
    if (!fresh && (it->second.first != a.diameter || it->second.second != a.density))
      throw std::runtime_error(path + ": atom type " + std::to_string(a.type) +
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
  for (const auto& [id, a] : atoms) {
    s.id.push_back(static_cast<int32_t>(s.id.size()));
    s.species.push_back(a.type == t_small ? kSmall : kLarge);
    s.radius.push_back(0.5 * a.diameter);
    s.position.push_back(a.x);
    s.velocity.push_back(a.v);
    s.omega.push_back(a.w);
  }
  int64_t n_small = std::count(s.species.begin(), s.species.end(), kSmall);
  s.params.scene.n_small = n_small;
  s.params.scene.n_large = static_cast<int64_t>(s.size()) - n_small;
  s.params.scene.n_total = 0;
  for (auto& w : s.wall_spring) w.assign(s.size(), Vec3::Zero());
  return s;
}

}  // namespace segwave
