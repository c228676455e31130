#include "dem/lammps_data.hpp"

#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "core/error.hpp"

namespace helica {

LammpsSphereData read_lammps_sphere_data(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(fmt::format("{}: cannot open LAMMPS data file", path));
  LammpsSphereData d;
  std::string line;
  long long natoms = -1;
  int lineno = 0;
  bool in_atoms = false;
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    const std::string body = hash == std::string::npos ? line : line.substr(0, hash);
    std::istringstream ss(body);
    if (!in_atoms) {
      if (lineno == 1) continue;  // title line
      if (body.find("atoms") != std::string::npos && natoms < 0) {
        ss >> natoms;
        continue;
      }
      double a, b;
      std::string w1, w2;
      if (body.find("xlo xhi") != std::string::npos && (ss >> a >> b)) d.box_lo.x() = a, d.box_hi.x() = b;
      else if (body.find("ylo yhi") != std::string::npos && (ss >> a >> b)) d.box_lo.y() = a, d.box_hi.y() = b;
      else if (body.find("zlo zhi") != std::string::npos && (ss >> a >> b)) d.box_lo.z() = a, d.box_hi.z() = b;
      else if (body.rfind("Atoms", 0) == 0) in_atoms = true;
      continue;
    }
    long long id;
    int type;
    double diam, rho, x, y, z;
    if (!(ss >> id >> type)) {
      if (!d.positions.empty() && body.find_first_not_of(" \t\r") != std::string::npos) break;  // next section
      continue;
    }
    if (!(ss >> diam >> rho >> x >> y >> z)) {
      throw Error(fmt::format("{}:{}: expected 'id type diameter density x y z' (atom_style sphere)", path, lineno));
    }
    d.positions.emplace_back(x, y, z);
    d.diameters.push_back(diam);
    d.densities.push_back(rho);
    if (static_cast<long long>(d.positions.size()) == natoms) break;
  }
  if (natoms < 0) throw Error(fmt::format("{}: no 'N atoms' header line", path));
  if (static_cast<long long>(d.positions.size()) != natoms) {
    throw Error(fmt::format("{}: header says {} atoms but {} were read", path, natoms, d.positions.size()));
  }
  return d;
}

}  // namespace helica
