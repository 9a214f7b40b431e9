// VTK XML PolyData (.vtp) snapshots for ParaView: the discs as points, the contact network
// as lines, and a .pvd collection that lists the snapshots in time.
//
// Discs (one vertex each): radius, velocity (lab frame: fluctuating + affine L r),
// fluctuating_velocity, omega, force, stress (per disc, measure/disc_stress.hpp, a 3x3
// tensor with zero z components), contacts. In ParaView: Glyph filter, sphere (or 2D disc)
// glyph, scale by "radius" with factor 2 (the glyph's diameter is 1).
// Contacts (one line per force-carrying contact, from disc i to the image of j it touches,
// so lines crossing the periodic boundary stick out of the cell): normal_force,
// tangential_force, force (on j), i, j.
#pragma once

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "gdem/core/minimum_image.hpp"
#include "gdem/core/types.hpp"
#include "gdem/measure/disc_stress.hpp"

namespace gdem::io {

namespace detail {
inline void vtk_array(std::string& out, const char* type, const char* name, int components,
                      const std::vector<double>& values) {
  char buf[64];
  out += "<DataArray type=\"";
  out += type;
  out += "\" Name=\"";
  out += name;
  out += "\" NumberOfComponents=\"" + std::to_string(components) + "\" format=\"ascii\">\n";
  for (std::size_t k = 0; k < values.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%.9g", values[k]);
    out += buf;
    out += (k + 1) % std::size_t(components) == 0 ? '\n' : ' ';
  }
  out += "</DataArray>\n";
}
inline void vtk_indices(std::string& out, const char* name, const std::vector<long>& values) {
  out += "<DataArray type=\"Int64\" Name=\"";
  out += name;
  out += "\" format=\"ascii\">\n";
  for (std::size_t k = 0; k < values.size(); ++k)
    out += std::to_string(values[k]) + ((k + 1) % 16 == 0 ? "\n" : " ");
  out += "\n</DataArray>\n";
}
inline void vtk_vec(std::vector<double>& a, const Vec2& v) {
  a.push_back(v.x());
  a.push_back(v.y());
  a.push_back(0.0);
}
inline std::string vtk_piece(std::size_t points, std::size_t verts, std::size_t lines) {
  return "<?xml version=\"1.0\"?>\n"
         "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
         "<PolyData>\n<Piece NumberOfPoints=\"" +
         std::to_string(points) + "\" NumberOfVerts=\"" + std::to_string(verts) +
         "\" NumberOfLines=\"" + std::to_string(lines) +
         "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
}
// The points and their cells ("Verts" or "Lines"), then the end of the document.
inline std::string vtk_geometry(std::string& out, const std::vector<double>& x, const char* cells,
                                const std::vector<long>& conn, const std::vector<long>& off) {
  out += "<Points>\n";
  vtk_array(out, "Float64", "position", 3, x);
  out += std::string("</Points>\n<") + cells + ">\n";
  vtk_indices(out, "connectivity", conn);
  vtk_indices(out, "offsets", off);
  out += std::string("</") + cells + ">\n</Piece>\n</PolyData>\n</VTKFile>\n";
  return std::move(out);
}
}  // namespace detail

/// The discs of `sim` as a .vtp document.
template <class Sim>
std::string vtk_discs(const Sim& sim) {
  const auto& p = sim.particles();
  const std::size_t n = p.size();
  const Mat2 h = sim.cell().h(), l = sim.cell().velocity_gradient();
  const auto sigma = measure::disc_stress(sim);
  std::vector<double> x, v, vf, f, st, radius(p.radius), omega(n, 0.0), contacts(n, 0.0);
  std::vector<long> conn(n), off(n);
  sim.for_each_contact([&](std::size_t i, std::size_t j, const Vec2&, const Vec2&) {
    contacts[i] += 1.0;
    contacts[j] += 1.0;
  });
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 r = h * Vec2(wrap_unit(p.s[i].x()), wrap_unit(p.s[i].y()));
    detail::vtk_vec(x, r);
    detail::vtk_vec(v, p.v[i] + l * r);
    detail::vtk_vec(vf, p.v[i]);
    detail::vtk_vec(f, p.f[i]);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) st.push_back(a < 2 && b < 2 ? sigma[i](a, b) : 0.0);
    if constexpr (Sim::rotating) omega[i] = p.angular.omega[i];
    conn[i] = long(i);
    off[i] = long(i + 1);
  }
  std::string out = detail::vtk_piece(n, n, 0);
  out += "<PointData Scalars=\"radius\" Vectors=\"velocity\" Tensors=\"stress\">\n";
  detail::vtk_array(out, "Float64", "radius", 1, radius);
  detail::vtk_array(out, "Float64", "velocity", 3, v);
  detail::vtk_array(out, "Float64", "fluctuating_velocity", 3, vf);
  detail::vtk_array(out, "Float64", "omega", 1, omega);
  detail::vtk_array(out, "Float64", "force", 3, f);
  detail::vtk_array(out, "Float64", "stress", 9, st);
  detail::vtk_array(out, "Float64", "contacts", 1, contacts);
  out += "</PointData>\n";
  return detail::vtk_geometry(out, x, "Verts", conn, off);
}

/// The contact network of `sim` (its last force evaluation) as a .vtp document.
template <class Sim>
std::string vtk_contacts(const Sim& sim) {
  const auto& p = sim.particles();
  const Mat2 h = sim.cell().h();
  std::vector<double> x, fn, ft, force, ci, cj;
  std::vector<long> conn, off;
  sim.for_each_contact([&](std::size_t i, std::size_t j, const Vec2& r, const Vec2& fi) {
    const Vec2 ri = h * Vec2(wrap_unit(p.s[i].x()), wrap_unit(p.s[i].y()));
    const Vec2 n = r.normalized();
    detail::vtk_vec(x, ri);
    detail::vtk_vec(x, ri + r);
    fn.push_back(-fi.dot(n));
    ft.push_back(fi.dot(perp(n)));
    detail::vtk_vec(force, -fi);
    ci.push_back(double(i));
    cj.push_back(double(j));
    conn.push_back(long(conn.size()));
    conn.push_back(long(conn.size()));
    off.push_back(long(conn.size()));
  });
  const std::size_t m = fn.size();
  std::string out = detail::vtk_piece(2 * m, 0, m);
  out += "<CellData Scalars=\"normal_force\" Vectors=\"force\">\n";
  detail::vtk_array(out, "Float64", "normal_force", 1, fn);
  detail::vtk_array(out, "Float64", "tangential_force", 1, ft);
  detail::vtk_array(out, "Float64", "force", 3, force);
  detail::vtk_array(out, "Float64", "i", 1, ci);
  detail::vtk_array(out, "Float64", "j", 1, cj);
  out += "</CellData>\n";
  return detail::vtk_geometry(out, x, "Lines", conn, off);
}

/// A ParaView collection (.pvd): the files with their times, in order.
struct Snapshot {
  double time;
  std::string file;  ///< relative to the .pvd
};
inline std::string vtk_collection(const std::vector<Snapshot>& list) {
  std::string out =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n";
  char buf[64];
  for (const auto& s : list) {
    std::snprintf(buf, sizeof buf, "%.12g", s.time);
    out += "<DataSet timestep=\"" + std::string(buf) + "\" part=\"0\" file=\"" + s.file + "\"/>\n";
  }
  return out + "</Collection>\n</VTKFile>\n";
}

}  // namespace gdem::io
