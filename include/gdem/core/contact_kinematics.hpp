// What the driver hands a contact law for one touching pair, and what the law returns.
#pragma once

namespace gdem {

/// Kinematics of one contact (T = double), or of simd::width contacts at once (T =
/// simd::Doubles, one contact per lane: the driver's vectorised kernel), in the contact
/// frame (n from disc i to disc j, t = n rotated by +90 degrees). The relative velocity of j with
/// respect to i at the contact point is v_rel = v~_j - v~_i + L r_ij - (R_i w_i + R_j w_j) t, the
/// affine term L r_ij included.
template <class T>
struct ContactKinematicsOf {
  T overlap;       ///< h = R_i + R_j - |r_ij| > 0 (length)
  T overlap_rate;  ///< dh/dt = -v_rel . n (length / time), positive while approaching
  T slip_rate;     ///< v_rel . t (length / time); left 0 for laws without tangential force
                   ///< and for those that do not read it (ContactLaw: reads_slip_rate)
  T reduced_mass;  ///< m_ij = m_i m_j / (m_i + m_j)
  /// Tangential relative displacement at the contact point over this step (length):
  /// t . (dr_j - dr_i + dt L r_ij) - (R_i dtheta_i + R_j dtheta_j), with dr, dtheta the
  /// step's displacements as the stepper predicted them (for Gear its Taylor series, so
  /// the spring is integrated to the scheme's order). 0 when the forces are re-evaluated
  /// without advancing time, and for laws without tangential force.
  T slip{};
  /// sqrt(m_ij), kept per pair by the driver so that dashpots need no square root per step.
  T sqrt_reduced_mass{};
};
using ContactKinematics = ContactKinematicsOf<double>;

/// Contact force on disc i: F_i = -fn n + ft t; disc j receives -F_i.
/// The torque on each disc is R ft (both discs, same sign).
template <class T>
struct ContactForceOf {
  T fn;  ///< normal force, positive in compression
  T ft;  ///< tangential force on i along t
};
using ContactForce = ContactForceOf<double>;

}  // namespace gdem
