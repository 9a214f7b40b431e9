// Stability limits: the critical time step of each integrator on the stiffest smooth mode
// of a pre-compressed periodic chain, against theory where there is one.
#define BOOST_TEST_MODULE stability
// GCC 12 with -march=native (AVX-512) warns, about 200 times, that Eigen's vector reductions in
// the eigensolver may use an uninitialised value: `_mm256_undefined_pd()`, the deliberately
// undefined pass-through operand of an intrinsic whose all-ones mask never reads it. A false
// positive in system headers, silenced before the first include of <immintrin.h>, in this file.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <boost/test/unit_test.hpp>

#include <cmath>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <random>
#include <sstream>

#include "gdem/catalogue.hpp"
#include "gdem/integrate/stability.hpp"
#include "gdem/measure/elastic_energy.hpp"
#include "gdem/measure/energy.hpp"
#include "support.hpp"

using namespace gdem;
using test::Steppers;

namespace {
constexpr double kn = 1e4;

// Whether the chain's zone-boundary mode (omega = 2 sqrt(kN/m), the highest mode of a chain)
// stays bounded for 4000 steps of dt = w_dt / omega.
template <class Step>
bool stable(double w_dt, double zeta) {
  using Sim = Simulation<contact::LinearFrictionless, Step, cell::Fixed, search::BruteForce>;
  // A mode small enough to grow as the linear one: 100 a stays far below the overlap (0.02),
  // and the dashpot's force far below the spring's, so that neither a contact's opening nor
  // the clamp at fN = 0 holds its growth (an unstable mode of strong damping grows mostly in
  // velocity: with a = 1e-6 the clamp held Gear's up to 17 % past its limit at zeta = 1).
  const double a = 1e-10;
  auto [p, h, spacing] = test::alternating_chain<false>(0.02, Vec2(a, 0.0));
  const double omega = 2.0 * std::sqrt(kn / p.mass[0]);
  contact::LinearFrictionless::Params prm;
  prm.normal.kn = kn;
  prm.normal.zeta = zeta;
  Sim sim(contact::LinearFrictionless(prm), cell::Fixed(h), search::BruteForce{}, std::move(p),
          w_dt / omega);
  for (int n = 0; n < 4000; ++n) {
    sim.step();
    const double u = (h * sim.particles().s[0]).x() - 0.5 * spacing;
    if (!(std::abs(u) < 100.0 * a)) return false;  // grew a hundredfold: unstable
  }
  return true;
}

// The critical omega dt, by bisection between a stable and an unstable value.
template <class Step>
double critical(double zeta) {
  double lo = 0.1, hi = 4.0;
  BOOST_REQUIRE(stable<Step>(lo, zeta));
  BOOST_REQUIRE(!stable<Step>(hi, zeta));
  return test::bisect_limit(lo, hi, [&](double w) { return stable<Step>(w, zeta); });
}
}  // namespace

BOOST_AUTO_TEST_CASE_TEMPLATE(critical_time_step_matches_the_declared_table, Step, Steppers) {
  for (double zeta : integrate::stability_zetas) {  // every entry of the table
    const double measured = critical<Step>(zeta);
    BOOST_TEST_MESSAGE("order " << Step::order << ": zeta " << zeta << " critical omega dt "
                                << measured);
    BOOST_TEST(measured == Step::stability_limit(zeta), boost::test_tools::tolerance(0.01));
  }
  // Theory for the table itself, the mode's damping ratio being z = sqrt(2) zeta (two
  // contacts, m_ij = m / 2).
  if constexpr (std::is_same_v<Step, integrate::Gear3>) {
    // Gear's map of (x, dt v, dt^2 a / 2, dt^3 b / 6) over one step of x'' = -w^2 x - 2 z w x'
    // (Pascal's predictor, the force at the predicted x and v, the corrector's coefficients):
    // stable while its spectral radius is at most 1, sqrt(2) undamped.
    const auto radius = [](double w, double z) {
      const double c[4] = {Step::c0, Step::c1, Step::c2, Step::c3};
      const double d[4] = {-0.5 * w * w, -z * w, -1.0, 0.0};  // (the corrector's difference)
      Eigen::Matrix4d pascal, correct = Eigen::Matrix4d::Identity();
      pascal << 1, 1, 1, 1, 0, 1, 2, 3, 0, 0, 1, 3, 0, 0, 0, 1;
      for (int r = 0; r < 4; ++r)
        for (int k = 0; k < 4; ++k) correct(r, k) += c[r] * d[k];
      return (correct * pascal).eigenvalues().cwiseAbs().maxCoeff();
    };
    for (double zeta : integrate::stability_zetas) {
      const double z = std::sqrt(2.0) * zeta;
      const double limit = test::bisect_limit(
          0.01, 4.0, [&](double w) { return radius(w, z) <= 1.0 + 1e-12; }, 1e-5);
      BOOST_TEST_MESSAGE("Gear 3, zeta " << zeta << ": linear theory " << limit << ", table "
                                         << Step::stability_limit(zeta));
      BOOST_TEST(Step::stability_limit(zeta) == limit, boost::test_tools::tolerance(0.004));
    }
    BOOST_TEST(Step::stability_limit(0.0) == std::sqrt(2.0), boost::test_tools::tolerance(0.001));
  } else {
    // Velocity Verlet with the damping force on the half-step velocity, and symplectic Euler
    // with it on the velocity before the kick (a leapfrog too: the same two-step map), are
    // stable for omega dt < 2 (sqrt(1 + z^2) - z).
    for (double zeta : integrate::stability_zetas) {
      const double z = std::sqrt(2.0) * zeta;
      BOOST_TEST(Step::stability_limit(zeta) == 2.0 * (std::sqrt(1.0 + z * z) - z),
                 boost::test_tools::tolerance(0.002));
    }
  }
}

namespace {
// A jammed frictionless packing (96 discs, radii 0.4 to 0.6, void ratio GVR, relaxed with
// damped contacts, and its stiffest vibration mode: omega_max^2 is the largest eigenvalue of
// M^-1/2 K M^-1/2, K the Hessian of the contacts' elastic energy (normal springs and their
// geometric term) at the relaxed configuration.
struct Packing {
  Particles<false> particles;
  Mat2 h;
  double omega_max, m_min;
};

const Packing& jammed_packing() {
  static const Packing packing = [] {
    using Sim = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Fixed,
                           search::VerletList>;
    auto p = test::random_discs<false>(96, 0.4, 0.6, 5);
    const Mat2 h = test::square(test::side_for_void_ratio(p, 0.15));
    contact::LinearFrictionless::Params prm;
    prm.normal.kn = kn;
    prm.normal.zeta = 0.7;
    const double m_min = *std::min_element(p.mass.begin(), p.mass.end());
    Sim sim(contact::LinearFrictionless(prm), cell::Fixed(h), search::VerletList(0.05),
            std::move(p), 0.02 * std::sqrt(m_min / kn));
    sim.run(30000);
    const auto& q = sim.particles();
    const Eigen::Index n = Eigen::Index(q.size());
    Eigen::MatrixXd k = Eigen::MatrixXd::Zero(2 * n, 2 * n);
    int contacts = 0;
    sim.for_each_contact([&](std::size_t i, std::size_t j, const Vec2& r, const Vec2&) {
      const double d = r.norm();
      const Vec2 nv = r / d;
      const double overlap = q.radius[i] + q.radius[j] - d;
      const Mat2 nn = nv * nv.transpose();
      const Mat2 block = kn * nn - kn * overlap / d * (Mat2::Identity() - nn);
      const auto a = Eigen::Index(2 * i), b = Eigen::Index(2 * j);
      k.block<2, 2>(a, a) += block;
      k.block<2, 2>(b, b) += block;
      k.block<2, 2>(a, b) -= block;
      k.block<2, 2>(b, a) -= block;
      ++contacts;
    });
    Eigen::VectorXd scale(2 * n);
    for (Eigen::Index i = 0; i < n; ++i)
      scale(2 * i) = scale(2 * i + 1) = 1.0 / std::sqrt(q.mass[std::size_t(i)]);
    const Eigen::MatrixXd d = scale.asDiagonal() * k * scale.asDiagonal();
    const double omega_max =
        std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(d, Eigen::EigenvaluesOnly)
                      .eigenvalues()
                      .maxCoeff());
    BOOST_TEST_MESSAGE("jammed packing: " << contacts << " contacts, kinetic energy "
                                          << measure::kinetic_energy(sim.particles())
                                          << ", omega_max^2 m_min / kN = "
                                          << omega_max * omega_max * m_min / kn);
    BOOST_REQUIRE(contacts > 2 * int(n));  // jammed: about Z = 4 contacts per disc
    return Packing{q, h, omega_max, m_min};
  }();
  return packing;
}

// Whether undamped vibrations about the packing, started by random velocities of 1e-7
// (displacements far below the overlaps, so no contact opens), stay below 1e-2 (a blow-up, 10^5
// times that) for 4000 steps of dt = w_dt / omega_max.
template <class Step>
bool packing_stable(double w_dt, double zeta) {
  using Sim = Simulation<contact::LinearFrictionless, Step, cell::Fixed, search::VerletList>;
  const Packing& pk = jammed_packing();
  auto p = pk.particles;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (auto& v : p.v) v = 1e-7 * Vec2(u(rng), u(rng));
  contact::LinearFrictionless::Params prm;
  prm.normal.kn = kn;
  prm.normal.zeta = zeta;
  Sim sim(contact::LinearFrictionless(prm), cell::Fixed(pk.h), search::VerletList(0.05),
          std::move(p), w_dt / pk.omega_max);
  for (int n = 0; n < 4000; ++n) {
    sim.step();
    for (const auto& v : sim.particles().v)
      if (!(v.norm() < 1e-2)) return false;  // a blow-up
  }
  return true;
}
}  // namespace

BOOST_AUTO_TEST_CASE_TEMPLATE(dense_packing_is_stable_up_to_the_limit_of_its_stiffest_mode, Step,
                              Steppers) {
  // Undamped, each mode of a linear network is an oscillator: the packing goes unstable at
  // omega_max dt = the stepper's single-oscillator limit (2 for Verlet, theory). Damped, the
  // modes mix; whatever the damping, the refusal bound max_dt_factor
  // (integrate/stability.hpp) must stay on the stable side of the measured limit.
  const Packing& pk = jammed_packing();
  for (double zeta : {0.0, 0.7, 1.0}) {
    double lo = 0.05, hi = 4.0;
    BOOST_REQUIRE(packing_stable<Step>(lo, zeta));
    BOOST_REQUIRE(!packing_stable<Step>(hi, zeta));
    lo = test::bisect_limit(lo, hi, [&](double w) { return packing_stable<Step>(w, zeta); });
    const double factor = lo / pk.omega_max / std::sqrt(pk.m_min / kn);
    BOOST_TEST_MESSAGE("order " << Step::order << ", zeta " << zeta
                                << ": packing critical omega_max dt " << lo << ", dt factor "
                                << factor << "; refusal bound "
                                << integrate::max_dt_factor<Step>(zeta));
    if (zeta == 0.0)
      BOOST_TEST(lo == Step::stability_limit(0.0), boost::test_tools::tolerance(0.01));
    BOOST_TEST(integrate::max_dt_factor<Step>(zeta) <= factor);
  }
}

namespace {
// The restitution of a head-on collision of two equal discs (radius 1/2) at relative speed
// 0.1, with dt = w_dt / omega, omega = sqrt(kN / m_ij) the contact's frequency.
template <class Step>
double restitution(double w_dt, double zeta) {
  using Sim = Simulation<contact::LinearFrictionless, Step, cell::Fixed, search::BruteForce>;
  auto p = test::discs<false>(test::square(10.0), {{Vec2(4.45, 5.0), 0.5, Vec2(0.05, 0.0)},
                                                   {Vec2(5.55, 5.0), 0.5, Vec2(-0.05, 0.0)}});
  const double omega = std::sqrt(kn / (0.5 * p.mass[0]));
  contact::LinearFrictionless::Params prm;
  prm.normal.kn = kn;
  prm.normal.zeta = zeta;
  Sim sim(contact::LinearFrictionless(prm), cell::Fixed(test::square(10.0)), search::BruteForce{},
          std::move(p), w_dt / omega);
  return test::collide(sim, 0.1, 10000000);
}
}  // namespace

BOOST_AUTO_TEST_CASE_TEMPLATE(a_damped_collision_creates_no_energy_below_the_refusal_bound, Step,
                              Steppers) {
  // A collision lasts a few steps at large dt, so its failure is not a growing mode but energy
  // created: restitution above 1. Scanned in omega dt steps of 0.01, the first such dt lies
  // far above the refusal bound (max_dt_factor, converted: omega dt = f sqrt(2) for two equal
  // discs of the smallest mass) and, for Verlet, near the single contact's stability limit
  // 2 (sqrt(1 + zeta^2) - zeta).
  for (double zeta : {0.3, 0.7, 1.0}) {
    double w = 0.01;
    while (restitution<Step>(w, zeta) <= 1.0 && w < 4.0) w += 0.01;
    const double bound = integrate::max_dt_factor<Step>(zeta) * std::sqrt(2.0);
    BOOST_TEST_MESSAGE("order " << Step::order << ", zeta " << zeta
                                << ": collision first gains energy at omega dt " << w
                                << " (single-contact Verlet limit "
                                << 2.0 * (std::sqrt(1.0 + zeta * zeta) - zeta)
                                << "); refusal bound omega dt " << bound << ", restitution there "
                                << restitution<Step>(bound, zeta) << " (converged "
                                << restitution<Step>(0.01, zeta) << ")");
    BOOST_TEST(w > 1.5 * bound);
    if constexpr (std::is_same_v<Step, integrate::VelocityVerlet>) {
      // (measured 0.90, 0.92 and 0.98 of the limit: a collision of a few steps starts to gain
      // energy a little below the growing mode of a lasting contact; the scan's step is 0.01)
      const double limit = 2.0 * (std::sqrt(1.0 + zeta * zeta) - zeta);
      BOOST_TEST(w >= 0.85 * limit);
      BOOST_TEST(w <= limit + 0.01);
    }
  }
}

BOOST_AUTO_TEST_CASE_TEMPLATE(collision_restitution_against_the_time_step, Step, Steppers) {
  // The accuracy side of the trade for one collision (docs/accuracy.md): the restitution
  // error against a converged run (dt factor 0.002) at the study's factor 0.02 and at larger
  // ones; omega dt = f sqrt(2) for two equal discs. The error is not monotonic (a contact
  // ends at a step boundary); asserted: within 4 % at f = 0.02, 8 % at f = 0.05.
  for (double zeta : {0.3, 0.7, 0.95}) {
    const double ref = restitution<Step>(0.002 * std::sqrt(2.0), zeta);
    std::ostringstream row;
    for (double f : {0.02, 0.05, 0.1, 0.2}) {
      const double err = restitution<Step>(f * std::sqrt(2.0), zeta) / ref - 1.0;
      row << " f " << f << ": " << 100.0 * err << " %;";
      if (f == 0.02) BOOST_TEST(std::abs(err) < 0.04);
      if (f == 0.05) BOOST_TEST(std::abs(err) < 0.08);
    }
    BOOST_TEST_MESSAGE("order " << Step::order << ", zeta " << zeta << ", e = " << ref << ":"
                                << row.str());
  }
}
