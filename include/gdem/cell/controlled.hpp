// A deformable periodic cell whose components are each strain- or stress-controlled.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "gdem/concepts.hpp"
#include "gdem/core/blow_up.hpp"
#include "gdem/core/types.hpp"

namespace gdem::cell {

/// How each component h_ab of the cell matrix is driven.
struct Control {
  enum class Mode { strain, stress };
  std::array<std::array<Mode, 2>, 2> mode{
      {{Mode::strain, Mode::strain}, {Mode::strain, Mode::strain}}};
  Mat2 velocity_gradient = Mat2::Zero();  ///< strain components: hdot_ab = (L h)_ab (1/time)
  Mat2 target_stress =
      Mat2::Zero();              ///< stress components: sigma_ext (force/length), compression > 0
  double mass = 0.0;             ///< cell mass M (mass units); 0 is invalid: see `default_mass`
  double damping = 0.0;          ///< nu (1/time): the cell equation's damping term -M nu hdot
  double max_strain_rate = 0.0;  ///< cap on |hdot_ab| / |h column b| (1/time); 0 = no cap

  bool is_stress(int a, int b) const { return mode[a][b] == Mode::stress; }

  /// Isotropic compression or expansion to sigma0 (diagonal stress-controlled).
  static Control isotropic(double sigma0, double mass) {
    Control c;
    c.mode[0][0] = c.mode[1][1] = Mode::stress;
    c.target_stress = sigma0 * Mat2::Identity();
    c.mass = mass;
    return c;
  }
  /// Simple shear at rate gamma_dot (hdot_xy = gamma_dot h_yy), h_xx fixed, sigma_yy = sigma_n.
  static Control simple_shear(double gamma_dot, double sigma_n, double mass) {
    Control c;
    c.mode[1][1] = Mode::stress;
    c.velocity_gradient(0, 1) = gamma_dot;
    c.target_stress(1, 1) = sigma_n;
    c.mass = mass;
    return c;
  }
};

/// Deformable periodic cell in the Parrinello-Rahman family.
///
/// Strain-controlled components follow an imposed velocity gradient: hdot_ab = (L h)_ab.
/// Stress-controlled components obey the cell equation of motion
///
///   M hddot_ab = [A (sigma_int - sigma_ext) h^-T]_ab - M nu hdot_ab,
///
/// so the cell expands while the internal compression exceeds the target. M is the cell
/// mass: its natural value is the total mass of the discs (`default_mass`), for which the
/// cell responds on the time a sound wave takes to cross the sample; nu damps it (contact
/// damping already damps it too, since contacts see the affine rate). Integrated with
/// semi-implicit Euler: hdot is updated in `correct` from the stress at t, h in `predict`.
/// An optional cap bounds |hdot_ab| by max_strain_rate times the length of column b.
///
/// The velocity gradient seen by the discs is L = hdot h^-1. When |a1.a2| > |a1|^2 / 2 (a
/// sheared cell past gamma = 1/2 for h_xx = h_yy) the cell re-bases its lattice, a2 -= k a1
/// (Lees-Edwards remap), which keeps the minimum image exact; `predict` returns k so the
/// driver maps the reduced positions (s_x += k s_y) and rebuilds its neighbour list.
///
/// The cell's first side lies along x and stays there: h(1, 0) = 0, and no control drives
/// it (its component (1, 0) strain-controlled at L(1, 0) = 0), as in LAMMPS's triclinic box.
/// Any 2D cell can be rotated so (the physics does not change), and the study's compressions
/// and shears keep it so. The contact kernel then skips h(1, 0) and L(1, 0)
/// (gdem::UpperTriangularCell): a sheared step ran 1.05-1.07x faster (docs/performance.md).
class Controlled {
 public:
  static constexpr bool deforming = true;
  static constexpr bool upper_triangular = true;

  Controlled(const Mat2& h, const Control& c) : control_(c), h_(h) {
    if (!(h.determinant() > 0.0)) throw std::invalid_argument("cell: det h must be positive");
    require_first_side_along_x(h);
    require_keeps_first_side(c);
    bool any_stress = false;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) any_stress = any_stress || c.is_stress(a, b);
    if (any_stress && !(c.mass > 0.0))
      throw std::invalid_argument("cell: a stress-controlled cell needs a positive mass");
    if (!(c.damping >= 0.0)) throw std::invalid_argument("cell: damping must be >= 0");
    if (!(c.max_strain_rate >= 0.0))
      throw std::invalid_argument("cell: max_strain_rate must be >= 0");
    impose_strain_rates();
    update();
  }

  /// Total mass of the discs: the cell mass for which the cell follows at the sample's
  /// acoustic time scale.
  template <class P>
  static double default_mass(const P& particles) {
    double m = 0.0;
    for (double mi : particles.mass) m += mi;
    return m;
  }

  const Mat2& h() const { return h_; }
  const Mat2& h_inv() const { return h_inv_; }
  const Mat2& h_dot() const { return h_dot_; }
  double area() const { return area_; }
  Mat2 velocity_gradient() const { return l_; }
  const Control& control() const { return control_; }
  void set_control(const Control& c) {
    require_keeps_first_side(c);
    control_ = c;
    impose_strain_rates();
    update();
  }
  /// Sets the damping rate nu of the cell equation (1/time).
  void set_damping(double nu) {
    if (!(nu >= 0.0)) throw std::invalid_argument("cell: damping must be >= 0");
    control_.damping = nu;
  }
  /// Sets the rates of the stress-controlled components (carrying a cell's motion over from
  /// another stage); the strain-controlled ones follow their imposed gradient.
  void set_h_dot(const Mat2& h_dot) {
    h_dot_ = h_dot;
    impose_strain_rates();
    update();
  }
  /// Integral of L dt since construction: (0,1) is the shear strain gamma of a simple shear.
  const Mat2& accumulated_strain() const { return strain_; }

  /// The cell's dynamic state, kept by checkpoints (io/archive.hpp).
  template <class Ar>
  void visit_state(Ar& ar) {
    ar("h", h_);
    ar("h_dot", h_dot_);
    ar("strain", strain_);
    ar("damping", control_.damping);
    if constexpr (Ar::loading) {
      ar.require(h_(1, 0) == 0.0 && h_dot_(1, 0) == 0.0, "h",
                 "a controlled cell's first side lies along x: h and h_dot must have no (1, 0) "
                 "component");
      update();
    }
  }

  /// The cell matrices a Controlled cell accepts: the first side along x, h(1, 0) = 0.
  static void require_first_side_along_x(const Mat2& h) {
    if (h(1, 0) == 0.0) return;
    std::ostringstream why;
    why.precision(17);
    why << "cell: a controlled cell's first side must lie along x (h(1, 0) = 0, as in LAMMPS's "
           "triclinic box), got h(1, 0) = "
        << h(1, 0) << ": rotate the sample first";
    throw std::invalid_argument(why.str());
  }
  /// The controls a Controlled cell accepts: none that drives h(1, 0).
  static void require_keeps_first_side(const Control& c) {
    if (c.is_stress(1, 0) || c.velocity_gradient(1, 0) != 0.0)
      throw std::invalid_argument(
          "cell: a control must keep the cell's first side along x: its component (1, 0) "
          "strain-controlled at velocity_gradient(1, 0) = 0");
  }

  int predict(double dt) {
    impose_strain_rates();
    h_ += dt * h_dot_;
    strain_ += dt * l_;
    const int k = remap();
    update();
    return k;
  }

  void correct(const Mat2& sigma, double dt) {
    const Mat2 force = area_ * (sigma - control_.target_stress) * h_inv_.transpose();
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) {
        if (!control_.is_stress(a, b)) continue;
        double& hd = h_dot_(a, b);
        hd += dt * (force(a, b) / control_.mass - control_.damping * hd);
        if (control_.max_strain_rate > 0.0) {
          const double cap = control_.max_strain_rate * h_.col(b).norm();
          hd = std::clamp(hd, -cap, cap);
        }
      }
    impose_strain_rates();
    update();
  }

 private:
  void impose_strain_rates() {
    const Mat2 lh = control_.velocity_gradient * h_;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b)
        if (!control_.is_stress(a, b)) h_dot_(a, b) = lh(a, b);
  }
  int remap() {
    const double a11 = h_.col(0).squaredNorm();
    const int k = static_cast<int>(std::lround(h_.col(0).dot(h_.col(1)) / a11));
    if (k != 0) {
      h_.col(1) -= k * h_.col(0);
      h_dot_.col(1) -= k * h_dot_.col(0);
    }
    return k;
  }
  void update() {
    area_ = h_.determinant();
    if (!(area_ > 0.0))
      throw BlowUp("the stress-controlled cell " +
                   std::string(std::isfinite(area_)
                                   ? "collapsed or inverted (det h = " + std::to_string(area_) + ")"
                                   : "has a non-finite shape") +
                   ": its rate outran the discs; give it more mass or damping, or cap its strain "
                   "rate (Control::mass, damping, max_strain_rate; in a protocol: cell.mass, "
                   "cell.damping_ratio, cell.max_strain_rate)");
    h_inv_ = h_.inverse();
    l_ = h_dot_ * h_inv_;
  }

  Control control_;
  Mat2 h_;
  Mat2 h_dot_ = Mat2::Zero();
  Mat2 h_inv_;
  Mat2 l_ = Mat2::Zero();
  Mat2 strain_ = Mat2::Zero();
  double area_ = 0.0;
};

static_assert(PeriodicCell<Controlled>, "cell::Controlled must satisfy gdem::PeriodicCell");

}  // namespace gdem::cell
