// LAMMPS data files (atom_style sphere, dimension 2), read and written as a gdem State.
//
// Mapping (LAMMPS "units lj" or any consistent set; gdem has no units of its own):
//  - box: a = (xhi - xlo, 0), b = (xy, yhi - ylo) are the columns of h (LAMMPS's restricted
//    triclinic cell); xz = yz = 0, z in [zlo, zhi] is ignored. A gdem cell that is not upper
//    triangular is written rotated (h = Q R, R upper triangular: positions and velocities
//    turn by Q^T, reduced coordinates stay).
//  - Atoms (# sphere): id type diameter density x y z [ix iy iz]. LAMMPS computes the mass as
//    density * 4/3 pi r^3 even in 2D; gdem's disc mass is rho pi r^2 with one areal density rho
//    for all discs. So a file is written with density_i = 3 rho / (4 r_i) (the same masses),
//    and read back with rho = m_i / (pi r_i^2), which must be the same for every disc.
//  - Velocities: id vx vy vz wx wy wz; gdem keeps vx, vy and the spin wz. gdem's v is the
//    fluctuating velocity: in a deforming cell LAMMPS's lab-frame velocity adds the affine
//    field (fix deform ... remap v), which this file does not carry.
//  - Not in a data file: tangential springs and cell rates (a state read from one has none).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gdem/core/minimum_image.hpp"
#include "gdem/io/atomic_file.hpp"
#include "gdem/io/json_reader.hpp"
#include "gdem/protocol/state.hpp"

namespace gdem::protocol {

/// The state as a LAMMPS data file (the text; see write_lammps_data).
inline std::string lammps_data(const State& st, const std::string& title = "gdem state") {
  // h = Q R with R upper triangular and a positive diagonal (Gram-Schmidt on the columns).
  const Vec2 a = st.h.col(0);
  const double lx = a.norm();
  const Vec2 e1 = a / lx, e2(-e1.y(), e1.x());
  Mat2 q;
  q << e1.x(), e2.x(), e1.y(), e2.y();
  const Mat2 r = q.transpose() * st.h;  // r(1, 0) = 0 up to rounding
  const double xy = r(0, 1), ly = r(1, 1);
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line,
                "LAMMPS data file: %s (written by gdem, atom_style sphere, dimension 2)\n\n"
                "%zu atoms\n1 atom types\n\n"
                "0 %.17g xlo xhi\n0 %.17g ylo yhi\n-0.5 0.5 zlo zhi\n%.17g 0 0 xy xz yz\n\n"
                "Atoms # sphere\n\n",
                title.c_str(), st.size(), lx, ly, xy);
  out += line;
  Mat2 rr = r;
  rr(1, 0) = 0.0;
  for (std::size_t i = 0; i < st.size(); ++i) {
    const Vec2 s(wrap_unit(st.s[i].x()), wrap_unit(st.s[i].y()));
    const Vec2 x = rr * s;
    std::snprintf(line, sizeof line, "%zu 1 %.17g %.17g %.17g %.17g 0 0 0 0\n", i + 1,
                  2.0 * st.radius[i], 3.0 * st.density / (4.0 * st.radius[i]), x.x(), x.y());
    out += line;
  }
  out += "\nVelocities\n\n";
  for (std::size_t i = 0; i < st.size(); ++i) {
    const Vec2 v = q.transpose() * st.v[i];
    std::snprintf(line, sizeof line, "%zu %.17g %.17g 0 0 0 %.17g\n", i + 1, v.x(), v.y(),
                  st.omega[i]);
    out += line;
  }
  return out;
}

inline void write_lammps_data(const std::filesystem::path& path, const State& st) {
  io::write_atomically(path, lammps_data(st, path.filename().string()));
}

namespace detail {
// The numbers of a line, or an error naming the file and line.
inline std::vector<double> numbers_of(const std::string& text, const std::string& where) {
  std::istringstream in(text);
  std::vector<double> out;
  std::string tok;
  while (in >> tok) {
    if (tok[0] == '#') break;
    char* end = nullptr;
    const double x = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !std::isfinite(x))
      throw io::InputError(where, "expected a number, got \"" + tok + "\"");
    out.push_back(x);
  }
  return out;
}
}  // namespace detail

/// Reads a LAMMPS data file (atom_style sphere) as a state; `name` labels errors
/// (name:line). The header keywords it needs are "atoms", "xlo xhi", "ylo yhi" (and
/// optionally "xy xz yz"); sections other than Atoms and Velocities are refused.
inline State parse_lammps_data(std::istream& in, const std::string& name) {
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  auto where = [&](std::size_t k) { return name + ":" + std::to_string(k + 1); };
  auto strip = [](std::string s) {
    if (const auto c = s.find('#'); c != std::string::npos) s.erase(c);
    const auto b = s.find_first_not_of(" \t\r"), e = s.find_last_not_of(" \t\r");
    return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
  };
  std::size_t n = 0, k = 1;  // line 0 is the title
  double lx = -1.0, ly = -1.0, xy = 0.0;
  Vec2 lo = Vec2::Zero();
  bool have_n = false;
  // (a header line's words as single-spaced: LAMMPS takes any blanks between them)
  auto squeezed = [](const std::string& s) {
    std::string out;
    for (const char c : s)
      if (c != ' ' && c != '\t')
        out += c;
      else if (!out.empty() && out.back() != ' ')
        out += ' ';
    return out;
  };
  for (; k < lines.size(); ++k) {
    const std::string l = squeezed(strip(lines[k]));
    if (l.empty()) continue;
    if (std::isalpha(static_cast<unsigned char>(l[0]))) break;  // the first section
    auto ends = [&](const std::string& key) {
      return l.size() > key.size() && l.compare(l.size() - key.size(), key.size(), key) == 0;
    };
    auto values = [&](const std::string& key, std::size_t count) {
      auto v = detail::numbers_of(l.substr(0, l.size() - key.size()), where(k));
      if (v.size() != count)
        throw io::InputError(
            where(k), "expected " + std::to_string(count) + " numbers before \"" + key + "\"");
      return v;
    };
    if (ends(" atoms")) {
      const auto v = values(" atoms", 1);
      if (!(v[0] >= 1.0 && v[0] <= 1e8 && v[0] == std::floor(v[0])))
        throw io::InputError(where(k), "the number of atoms must be a positive integer");
      n = std::size_t(v[0]);
      have_n = true;
    } else if (ends(" xlo xhi")) {
      const auto v = values(" xlo xhi", 2);
      lx = v[1] - v[0];
      lo.x() = v[0];
    } else if (ends(" ylo yhi")) {
      const auto v = values(" ylo yhi", 2);
      ly = v[1] - v[0];
      lo.y() = v[0];
    } else if (ends(" xy xz yz")) {
      const auto v = values(" xy xz yz", 3);
      if (v[1] != 0.0 || v[2] != 0.0) throw io::InputError(where(k), "a 2D cell needs xz = yz = 0");
      xy = v[0];
    } else if (ends(" atom types") || ends(" zlo zhi")) {
      continue;
    } else {
      throw io::InputError(where(k),
                           "header line not understood for atom_style sphere in 2D: \"" + l + "\"");
    }
  }
  if (!have_n) throw io::InputError(name, "no \"N atoms\" line in the header");
  if (!(lx > 0.0) || !(ly > 0.0))
    throw io::InputError(name, "needs \"xlo xhi\" and \"ylo yhi\" lines with hi > lo");
  // every atom is a row of the Atoms section: a count beyond the lines that follow is refused
  // before anything is allocated for it
  if (n > lines.size() - k)
    throw io::InputError(name, std::to_string(n) + " atoms declared, but only " +
                                   std::to_string(lines.size() - k) + " lines follow the header");
  State st;
  st.h << lx, xy, 0.0, ly;
  const Mat2 hi = st.h.inverse();
  st.radius.assign(n, 0.0);
  st.s.assign(n, Vec2::Zero());
  st.v.assign(n, Vec2::Zero());
  st.omega.assign(n, 0.0);
  std::vector<double> mass(n, 0.0);
  std::vector<bool> seen_atom(n, false), seen_velocity(n, false);
  bool atoms = false;
  while (k < lines.size()) {
    const std::string section = strip(lines[k]);
    const std::size_t header = k;
    if (section != "Atoms" && section != "Velocities")
      throw io::InputError(where(k), "section \"" + section +
                                         "\" not supported (atom_style sphere: Atoms, Velocities)");
    if (section == "Atoms" && lines[k].find('#') != std::string::npos &&
        strip(lines[k].substr(lines[k].find('#') + 1)) != "sphere")
      throw io::InputError(where(k), "Atoms must be in atom_style sphere (\"Atoms # sphere\")");
    ++k;
    std::size_t count = 0;
    for (; k < lines.size(); ++k) {
      const std::string l = strip(lines[k]);
      if (l.empty()) {
        if (count > 0) break;  // the blank line after the section's rows
        continue;
      }
      if (std::isalpha(static_cast<unsigned char>(l[0]))) break;
      const auto v = detail::numbers_of(l, where(k));
      const bool is_atoms = section == "Atoms";
      if (is_atoms ? (v.size() != 7 && v.size() != 10) : v.size() != 7)
        throw io::InputError(where(k), is_atoms ? "expected: id type diameter density x y z "
                                                  "[ix iy iz]"
                                                : "expected: id vx vy vz wx wy wz");
      if (!(v[0] >= 1.0 && v[0] <= double(n) && v[0] == std::floor(v[0])))
        throw io::InputError(where(k), "atom id must be an integer from 1 to " + std::to_string(n));
      const auto i = std::size_t(v[0]) - 1;
      auto& seen = is_atoms ? seen_atom : seen_velocity;
      if (seen[i]) throw io::InputError(where(k), "atom id " + std::to_string(i + 1) + " repeated");
      seen[i] = true;
      ++count;
      if (is_atoms) {
        const double r = 0.5 * v[2];
        if (!(r > 0.0) || !(v[3] > 0.0))
          throw io::InputError(where(k), "diameter and density must be positive (discs)");
        st.radius[i] = r;
        mass[i] = v[3] * 4.0 / 3.0 * pi * r * r * r;
        const Vec2 s = hi * (Vec2(v[4], v[5]) - lo);
        st.s[i] = Vec2(wrap_unit(s.x()), wrap_unit(s.y()));
      } else {
        st.v[i] = Vec2(v[1], v[2]);
        st.omega[i] = v[6];
      }
    }
    if (count != n)
      throw io::InputError(where(header), section + " lists " + std::to_string(count) + " of " +
                                              std::to_string(n) + " atoms");
    atoms = atoms || section == "Atoms";
    while (k < lines.size() && strip(lines[k]).empty()) ++k;
  }
  if (!atoms) throw io::InputError(name, "no Atoms section");
  // One areal density for all discs (gdem's mass model).
  st.density = mass[0] / (pi * st.radius[0] * st.radius[0]);
  for (std::size_t i = 1; i < n; ++i) {
    const double rho = mass[i] / (pi * st.radius[i] * st.radius[i]);
    if (std::abs(rho - st.density) > 1e-9 * st.density)
      throw io::InputError(
          name, "atom " + std::to_string(i + 1) + " has areal density " + std::to_string(rho) +
                    ", atom 1 " + std::to_string(st.density) +
                    ": gdem needs one mass per area (density_i = 3 rho / (4 r_i))");
  }
  require_distinct_positions(st, name + ": Atoms", "atom ids", 1);
  return st;
}

inline State read_lammps_data(const std::filesystem::path& path) {
  std::ifstream in = io::open_input(path.string(), "LAMMPS data file");
  return parse_lammps_data(in, path.string());
}

}  // namespace gdem::protocol
