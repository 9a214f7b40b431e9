// The state file: a State as JSON, exact (doubles round-trip), validated on reading.
#pragma once

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "gdem/io/atomic_file.hpp"
#include "gdem/io/json_reader.hpp"
#include "gdem/protocol/lammps_data.hpp"
#include "gdem/protocol/state.hpp"

namespace gdem::protocol {

inline nlohmann::json mat_json(const Mat2& m) {
  return nlohmann::json::array(
      {nlohmann::json::array({m(0, 0), m(0, 1)}), nlohmann::json::array({m(1, 0), m(1, 1)})});
}

/// {"format": "gdem-state", "version": 1, "density", "time", "h": [[hxx, hxy], [hyx, hyy]],
///  "h_dot", "discs": {"radius": [...], "s": [[sx, sy]...], "v": [[vx, vy]...],
///  "omega": [...]}, "springs": [[i, j, u]...]} — s are reduced coordinates in [0,1)^2
///  (others are wrapped into it when read). A state at rest may leave out what is zero or
///  empty: "h_dot", "v", "omega" and "springs" (a packing written by hand, or by a frictionless
///  code, has neither spins nor tangential springs).
inline nlohmann::json to_json(const State& st) {
  nlohmann::json d;
  d["radius"] = st.radius;
  auto& s = d["s"] = nlohmann::json::array();
  auto& v = d["v"] = nlohmann::json::array();
  for (std::size_t i = 0; i < st.size(); ++i) {
    s.push_back({st.s[i].x(), st.s[i].y()});
    v.push_back({st.v[i].x(), st.v[i].y()});
  }
  d["omega"] = st.omega;
  nlohmann::json sp = nlohmann::json::array();
  for (const auto& k : st.springs) sp.push_back({k.i, k.j, k.u});
  return {{"format", "gdem-state"},
          {"version", 1},
          {"density", st.density},
          {"time", st.time},
          {"h", mat_json(st.h)},
          {"h_dot", mat_json(st.h_dot)},
          {"discs", d},
          {"springs", sp}};
}

inline void write_state(const std::filesystem::path& path, const State& st) {
  io::write_atomically(path, to_json(st).dump() + "\n");
}

namespace detail {
inline double finite(const nlohmann::json& v, const std::string& path) {
  if (!v.is_number())
    io::JsonObject::fail(path, "expected a number, got " + io::JsonObject::shown(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) io::JsonObject::fail(path, "must be finite");
  return x;
}
inline Vec2 pair_of(const nlohmann::json& v, const std::string& path) {
  if (!v.is_array() || v.size() != 2)
    io::JsonObject::fail(path, "expected [x, y], got " + io::JsonObject::shown(v));
  return {finite(v[0], path + "[0]"), finite(v[1], path + "[1]")};
}
inline Mat2 mat_of(const nlohmann::json& v, const std::string& path) {
  if (!v.is_array() || v.size() != 2) io::JsonObject::fail(path, "expected [[xx, xy], [yx, yy]]");
  Mat2 m;
  m.row(0) = pair_of(v[0], path + "[0]").transpose();
  m.row(1) = pair_of(v[1], path + "[1]").transpose();
  return m;
}
}  // namespace detail

/// Parses and validates a state document; errors name the JSON path (prefixed by `where`).
inline State state_from_json(const nlohmann::json& j, const std::string& where) {
  io::JsonObject o(j, where);
  if (o.string_required("format") != "gdem-state")
    io::JsonObject::fail(o.path_of("format"), "expected \"gdem-state\"");
  o.integer("version", 1, 1, 1);
  State st;
  st.density = o.number_required("density", 0.0, HUGE_VAL, true);
  st.time = o.number("time", 0.0, 0.0, HUGE_VAL);
  st.h = detail::mat_of(o.get("h"), o.path_of("h"));
  if (const double det = st.h.determinant(); !(det > 0.0 && std::isnormal(det)))
    io::JsonObject::fail(o.path_of("h"), "det h must be positive (and a normal number), got " +
                                             io::JsonObject::num(det));
  st.h_dot = o.has("h_dot") ? detail::mat_of(o.get("h_dot"), o.path_of("h_dot")) : Mat2::Zero();
  auto d = o.object("discs");
  const auto& r = d.array("radius");
  const auto& s = d.array("s");
  const std::size_t n = r.size();
  // (absent velocities and spins are zero: n zeros in their place, made only then)
  nlohmann::json at_rest, pairs_at_rest;
  if (!d.has("v")) pairs_at_rest = nlohmann::json(n, {0.0, 0.0});
  if (!d.has("omega")) at_rest = nlohmann::json(n, nlohmann::json(0.0));
  const auto& v = d.has("v") ? d.array("v") : pairs_at_rest;
  const auto& w = d.has("omega") ? d.array("omega") : at_rest;
  if (n == 0) io::JsonObject::fail(d.path_of("radius"), "no discs");
  for (const auto* a : {&s, &v, &w})
    if (a->size() != n)
      io::JsonObject::fail(d.path(), "radius, s, v and omega must have the same length (" +
                                         std::to_string(n) + " radii)");
  for (std::size_t i = 0; i < n; ++i) {
    std::string k = "[";  // (not "[" + ...: g++ 12 warns falsely, -Wrestrict)
    k += std::to_string(i);
    k += "]";
    const double ri = detail::finite(r[i], d.path_of("radius") + k);
    if (!(ri > 0.0))
      io::JsonObject::fail(d.path_of("radius") + k, "radius must be positive, got " + r[i].dump());
    st.radius.push_back(ri);
    // (wrapped into the cell, as LAMMPS's read_data does: a periodic image is the same disc)
    const Vec2 si = detail::pair_of(s[i], d.path_of("s") + k);
    st.s.emplace_back(wrap_unit(si.x()), wrap_unit(si.y()));
    st.v.push_back(detail::pair_of(v[i], d.path_of("v") + k));
    st.omega.push_back(detail::finite(w[i], d.path_of("omega") + k));
  }
  d.finish();
  const nlohmann::json no_springs = nlohmann::json::array();
  const auto& sp = o.has("springs") ? o.array("springs") : no_springs;
  for (std::size_t k = 0; k < sp.size(); ++k) {
    const std::string p = o.path_of("springs") + "[" + std::to_string(k) + "]";
    const auto& e = sp[k];
    if (!e.is_array() || e.size() != 3 || !e[0].is_number_unsigned() || !e[1].is_number_unsigned())
      io::JsonObject::fail(p, "expected [i, j, u], got " + io::JsonObject::shown(e));
    const auto i = e[0].get<std::uint64_t>(), jj = e[1].get<std::uint64_t>();
    if (!(i < jj && jj < n)) io::JsonObject::fail(p, "needs i < j < number of discs");
    const Spring spring{std::uint32_t(i), std::uint32_t(jj), detail::finite(e[2], p + "[2]")};
    if (!st.springs.empty() &&
        !(st.springs.back().i < spring.i ||
          (st.springs.back().i == spring.i && st.springs.back().j < spring.j)))
      io::JsonObject::fail(p, "springs must be sorted by (i, j) without repeats");
    st.springs.push_back(spring);
  }
  o.finish();
  require_distinct_positions(st, d.path_of("s"));
  return st;
}

/// Reads a state file: gdem's JSON state, or a LAMMPS data file (protocol/lammps_data.hpp),
/// told apart by their first character ('{' for JSON). A file that starts with '{' but is not
/// JSON is read as a LAMMPS data file whose title line starts so, unless it is named *.json.
inline State read_state(const std::filesystem::path& path) {
  {
    std::ifstream in = io::open_input(path.string(), "state file");
    char c = ' ';
    while (in.get(c) && std::isspace(static_cast<unsigned char>(c))) {
    }
    if (in && c != '{') return read_lammps_data(path);
  }
  nlohmann::json j;
  try {
    j = io::read_json_file(path.string(), "state file");
  } catch (const io::InputError& not_json) {
    if (path.extension() == ".json") throw;
    try {
      return read_lammps_data(path);
    } catch (const io::InputError& e) {
      throw io::InputError(path.string(), std::string("neither a gdem state (") + not_json.what() +
                                              ") nor a LAMMPS data file (" + e.what() + ")");
    }
  }
  return state_from_json(j, path.string() + ":$");
}

}  // namespace gdem::protocol
