// Only what the scene requires exists: compile-time checks on state and storage, and a full
// instantiation of every configuration in the catalogue.
#define BOOST_TEST_MODULE traits
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>
#include <type_traits>
#include <vector>

#include "gdem/catalogue.hpp"
#include "gdem/prep/lattice.hpp"

using namespace gdem;

// Every named configuration, instantiated in full (all member functions).
template class gdem::Simulation<contact::LinearFrictionless, integrate::Gear3, cell::Fixed,
                                search::VerletList>;
template class gdem::Simulation<contact::LinearFrictional, integrate::Gear3, cell::Fixed,
                                search::VerletList>;
template class gdem::Simulation<contact::LinearFrictionless, integrate::Gear3, cell::Controlled,
                                search::VerletList>;
template class gdem::Simulation<contact::LinearFrictional, integrate::Gear3, cell::Controlled,
                                search::VerletList>;
static_assert(std::is_same_v<catalogue::FrictionalControlled,
                             Simulation<contact::LinearFrictional, integrate::Gear3,
                                        cell::Controlled, search::VerletList>>);

// A simulation is a value: copyable and assignable (snapshots, ensembles of runs).
static_assert(std::is_copy_constructible_v<catalogue::FrictionalControlled> &&
              std::is_copy_assignable_v<catalogue::FrictionalControlled>);
static_assert(std::is_copy_assignable_v<catalogue::FrictionlessFixed>);

// A frictionless scene: no tangential history, no angular state, no angular derivatives.
using Frictionless = catalogue::FrictionlessFixed;
static_assert(!Frictionless::rotating, "a frictionless scene must not rotate");
static_assert(!Frictionless::stores_history, "a frictionless scene must store no contact history");
static_assert(std::is_empty_v<Frictionless::HistoryStore>);
static_assert(std::is_empty_v<AngularState<false>>);
static_assert(sizeof(Particles<false>) + sizeof(AngularState<true>) <= sizeof(Particles<true>),
              "the angular arrays must exist only in rotating scenes");
static_assert(std::is_empty_v<decltype(integrate::Gear3::Data<false>::angular)>);
static_assert(sizeof(integrate::Gear3::Data<false>) < sizeof(integrate::Gear3::Data<true>));
static_assert(std::is_empty_v<integrate::VelocityVerlet::Data<true>>);
// the step's increments (the springs' slip) stored only by a stepper that cannot give them as
// dt v and dt w: a kick-drift scene carries no such arrays
static_assert(!StoresIncrements<integrate::VelocityVerlet> &&
              !StoresIncrements<integrate::SymplecticEuler> && StoresIncrements<integrate::Gear3>);
static_assert(sizeof(AngularState<true>) == 3 * sizeof(std::vector<double>));
static_assert(std::is_empty_v<integrate::SymplecticEuler::Data<true>>);

// A frictional scene has both.
using Frictional = catalogue::FrictionalFixed;
static_assert(Frictional::rotating && Frictional::stores_history);

// A fixed cell has no cell dynamics: no rates, no mass, no control; just h and its inverse.
static_assert(!cell::Fixed::deforming, "a fixed cell must not deform");
static_assert(sizeof(cell::Fixed) <= 2 * sizeof(Mat2) + alignof(Mat2),
              "a fixed cell holds h, h^-1 and the area only");
template <class C>
concept HasCellDynamics = requires(const C& c) {
  c.h_dot();
  c.control();
};
static_assert(!HasCellDynamics<cell::Fixed> && HasCellDynamics<cell::Controlled>);
static_assert(cell::Controlled::deforming);

namespace {
template <class Sim>
void run_a_little() {
  prep::LatticeSpec spec;
  spec.nx = spec.ny = 8;
  auto sample = prep::square_lattice<Sim::rotating>(spec);
  for (std::size_t i = 0; i < sample.particles.size(); ++i)
    sample.particles.v[i] = Vec2(std::sin(double(i)), std::cos(3.0 * double(i)));
  const double dt = 1e-4;
  auto make_cell = [&] {
    if constexpr (Sim::CellType::deforming)
      return cell::Controlled(sample.h, cell::Control::isotropic(1.0, 10.0));
    else
      return cell::Fixed(sample.h);
  };
  Sim sim(typename Sim::LawType{}, make_cell(), search::VerletList(0.05), sample.particles, dt);
  sim.run(2000);
  BOOST_TEST(sim.steps() == 2000u);
  BOOST_TEST(sim.time() == 2000 * dt, boost::test_tools::tolerance(1e-12));
  for (const auto& s : sim.particles().s) BOOST_TEST(std::isfinite(s.norm()));
  BOOST_TEST(sim.pairs().size() > 0u);
}
}  // namespace

BOOST_AUTO_TEST_CASE(every_catalogue_configuration_runs) {
  run_a_little<catalogue::FrictionlessFixed>();
  run_a_little<catalogue::FrictionalFixed>();
  run_a_little<catalogue::FrictionlessControlled>();
  run_a_little<catalogue::FrictionalControlled>();
}

BOOST_AUTO_TEST_CASE(a_frictionless_run_allocates_no_history_and_no_spin) {
  prep::LatticeSpec spec;
  spec.nx = spec.ny = 8;
  auto sample = prep::square_lattice<false>(spec);
  // (one level: the lattice's neighbours, apart, are in the list)
  Frictionless sim(contact::LinearFrictionless{}, cell::Fixed(sample.h),
                   search::VerletList(0.05, 0.05), sample.particles, 1e-4);
  sim.run(10);
  BOOST_TEST(sim.pairs().size() > 0u);
  static_assert(std::is_same_v<std::remove_cvref_t<decltype(sim.history())>, detail::NoStorage>);
}

template <class P>
concept HasSpin = requires(P p) {
  p.angular.omega;
};
static_assert(!HasSpin<Particles<false>> && HasSpin<Particles<true>>,
              "only rotating particles carry a spin");

// The steppers' per-disc hooks (gdem::Stepper), on which the driver's fused passes rely:
// predict calls after(i) exactly once, when disc i is moved for good (or, with AVX-512, once
// for each group of four discs, shown the values it stored: after(i, group, moved)); correct
// calls before(i) exactly once, before it reads disc i's force or torque. Checked against the
// same step without hooks, bit for bit.
namespace {
// A predict hook that keeps the increments it is shown in groups (gdem::KeepsIncrements), as
// the driver's records do: the stepper then leaves its own arrays of them alone.
struct KeepingHook {
  static constexpr bool keeps_increments = true;
  std::vector<Vec2>* dr;
  std::vector<double>* dtheta;
  std::vector<int>* in_group;
  void operator()(std::size_t) const {}
  template <class Group>
  void operator()(std::size_t i, const Group& g, const simd::Moved4& m) const {
    for (std::size_t l = 0; l < g.size(); ++l) {
      (*dr)[i + l] = Vec2(m.dr[2 * l], m.dr[2 * l + 1]);
      (*dtheta)[i + l] = m.dtheta[l];
      ++(*in_group)[i + l];
    }
  }
};
static_assert(KeepsIncrements<KeepingHook> && KeepsIncrements<const KeepingHook&> &&
              !KeepsIncrements<NoDiscHook>);

template <class S, bool R>
void check_hooks() {
  prep::LatticeSpec spec;
  spec.nx = spec.ny = 5;
  auto p = prep::square_lattice<R>(spec).particles;
  const std::size_t n = p.size();
  std::vector<Vec2> f(n);
  std::vector<double> torque(n);
  for (std::size_t i = 0; i < n; ++i) {
    p.v[i] = Vec2(std::sin(double(i)), std::cos(2.0 * double(i)));
    f[i] = Vec2(std::cos(5.0 * double(i)), 0.3 * std::sin(double(i)));
    torque[i] = 0.1 * std::sin(7.0 * double(i));
    p.f[i] = 0.5 * f[i];
    if constexpr (R) {
      p.angular.omega[i] = std::cos(double(i));
      p.angular.torque[i] = 0.5 * torque[i];
    }
  }
  const double dt = 1e-3;
  const Mat2 h_inv = (Mat2() << 0.5, 0.1, 0.0, 0.4).finished();
  typename S::template Data<R> d{};
  S::initialise(p, d, dt);
  auto q = p;
  auto dq = d;

  // what each disc shows the hook: read from the arrays (after(i)), or, four discs at a time,
  // the values the pass holds (after(i, group, moved), simd::Moved4)
  std::vector<int> calls(n, 0);
  std::vector<Vec2> s_seen(n), v_seen(n), dr_seen(n);
  std::vector<double> w_seen(n), dtheta_seen(n);
  constexpr bool increments = R && StoresIncrements<S>;
  S::predict(p, d, dt, h_inv, [&](std::size_t i, const auto&... group) {
    if constexpr (sizeof...(group) == 0) {
      ++calls[i];
      s_seen[i] = p.s[i];
      v_seen[i] = p.v[i];
      if constexpr (R) w_seen[i] = p.angular.omega[i];
      if constexpr (increments) {
        dr_seen[i] = d.angular.dr[i];
        dtheta_seen[i] = d.angular.dtheta[i];
      }
    } else {
      const auto& [g, m] = std::tie(group...);
      for (std::size_t l = 0; l < g.size(); ++l) {
        ++calls[i + l];
        s_seen[i + l] = Vec2(m.s[2 * l], m.s[2 * l + 1]);
        v_seen[i + l] = Vec2(m.v[2 * l], m.v[2 * l + 1]);
        w_seen[i + l] = m.w[l];
        dr_seen[i + l] = Vec2(m.dr[2 * l], m.dr[2 * l + 1]);
        dtheta_seen[i + l] = m.dtheta[l];
      }
    }
  });
  if constexpr (increments) {  // kept by the hook: shown in groups, stored only where not
    auto pk = q;
    auto dk = dq;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::fill(dk.angular.dr.begin(), dk.angular.dr.end(), Vec2(nan, nan));
    std::fill(dk.angular.dtheta.begin(), dk.angular.dtheta.end(), nan);
    std::vector<Vec2> dr_kept(n, Vec2(nan, nan));
    std::vector<double> dtheta_kept(n, nan);
    std::vector<int> in_group(n, 0);
    S::predict(pk, dk, dt, h_inv, KeepingHook{&dr_kept, &dtheta_kept, &in_group});
    S::predict(q, dq, dt, h_inv);
    for (std::size_t i = 0; i < n; ++i) {
      BOOST_TEST(pk.s[i] == q.s[i]);
      if (in_group[i] == 1)  // (with AVX-512)
        BOOST_TEST((dr_kept[i] == dq.angular.dr[i] && dtheta_kept[i] == dq.angular.dtheta[i] &&
                    std::isnan(dk.angular.dr[i].x()) && std::isnan(dk.angular.dtheta[i])));
      else
        BOOST_TEST((in_group[i] == 0 && dk.angular.dr[i] == dq.angular.dr[i] &&
                    dk.angular.dtheta[i] == dq.angular.dtheta[i]));
    }
    BOOST_TEST(std::count(in_group.begin(), in_group.end(), 1) ==
               (simd::transposes ? long(n) : 0L));
  } else {
    S::predict(q, dq, dt, h_inv);
  }
  for (std::size_t i = 0; i < n; ++i) {
    BOOST_TEST(calls[i] == 1);
    BOOST_TEST((s_seen[i] == q.s[i] && v_seen[i] == q.v[i] && p.s[i] == q.s[i]));
    if constexpr (R)
      BOOST_TEST((p.angular.omega[i] == q.angular.omega[i] && w_seen[i] == q.angular.omega[i]));
    if constexpr (increments)
      BOOST_TEST((d.angular.dr[i] == dq.angular.dr[i] && dr_seen[i] == dq.angular.dr[i] &&
                  d.angular.dtheta[i] == dq.angular.dtheta[i] &&
                  dtheta_seen[i] == dq.angular.dtheta[i]));
  }

  // correct: the hook supplies the new forces (the arrays hold NaN until it does)
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::fill(calls.begin(), calls.end(), 0);
  for (std::size_t i = 0; i < n; ++i) {
    p.f[i] = Vec2(nan, nan);
    q.f[i] = f[i];
    if constexpr (R) {
      p.angular.torque[i] = nan;
      q.angular.torque[i] = torque[i];
    }
  }
  S::correct(p, d, dt, h_inv, [&](std::size_t i) {
    ++calls[i];
    p.f[i] = f[i];
    if constexpr (R) p.angular.torque[i] = torque[i];
  });
  S::correct(q, dq, dt, h_inv);
  for (std::size_t i = 0; i < n; ++i) {
    BOOST_TEST(calls[i] == 1);
    BOOST_TEST((p.s[i] == q.s[i] && p.v[i] == q.v[i]));
    if constexpr (R) BOOST_TEST(p.angular.omega[i] == q.angular.omega[i]);
  }
}

// A stepper that declares increments_are_dt_velocity moves each disc, over predict, by
// exactly dt v of the velocity it leaves (to the rounding of the position's sum): the contact
// kernel then forms the step's displacements as dt (v_j - v_i) and its rotations as dt w
// (Simulation::increments_from_velocity), and the stepper stores neither. Gear's increments
// are Taylor series in dt: it must not declare it, its displacement differs from dt v, and it
// stores its increments for the kernel (dr, the displacement it made, and dtheta != dt w).
template <class S>
bool increments_are_dt_velocity() {
  prep::LatticeSpec spec;
  spec.nx = spec.ny = 4;
  auto p = prep::square_lattice<true>(spec).particles;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.v[i] = Vec2(std::sin(double(i)), std::cos(3.0 * double(i)));
    p.f[i] = Vec2(std::cos(5.0 * double(i)), 0.3);
    p.angular.omega[i] = std::cos(double(i));
    p.angular.torque[i] = 0.1 * std::sin(7.0 * double(i));
  }
  const double dt = 1.7e-3;
  typename S::template Data<true> d{};
  S::initialise(p, d, dt);
  const auto s0 = p.s;
  S::predict(p, d, dt, Mat2::Identity());
  bool all = true;
  std::size_t rotations_differ = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec2 moved = p.s[i] - s0[i];
    all = all && (moved - dt * p.v[i]).cwiseAbs().maxCoeff() <= 1e-15 * (1.0 + s0[i].norm());
    if constexpr (!IncrementsFromVelocity<S>) {
      BOOST_TEST((d.angular.dr[i] - moved).norm() <= 1e-15 * (1.0 + s0[i].norm()));
      rotations_differ += d.angular.dtheta[i] != dt * p.angular.omega[i];
    }
  }
  if constexpr (!IncrementsFromVelocity<S>)  // (all but the discs with no torque)
    BOOST_TEST(rotations_differ > p.size() / 2);
  return all;
}
}  // namespace

BOOST_AUTO_TEST_CASE(steppers_that_declare_velocity_increments_move_the_discs_by_exactly_dt_v) {
  static_assert(IncrementsFromVelocity<integrate::VelocityVerlet>);
  static_assert(IncrementsFromVelocity<integrate::SymplecticEuler>);
  static_assert(!IncrementsFromVelocity<integrate::Gear3>);
  BOOST_TEST(increments_are_dt_velocity<integrate::VelocityVerlet>());
  BOOST_TEST(increments_are_dt_velocity<integrate::SymplecticEuler>());
  BOOST_TEST(!increments_are_dt_velocity<integrate::Gear3>());
}

BOOST_AUTO_TEST_CASE(steppers_call_their_hooks_once_per_disc_where_the_driver_needs_them) {
  check_hooks<integrate::VelocityVerlet, false>();
  check_hooks<integrate::VelocityVerlet, true>();
  check_hooks<integrate::SymplecticEuler, false>();
  check_hooks<integrate::SymplecticEuler, true>();
  check_hooks<integrate::Gear3, false>();
  check_hooks<integrate::Gear3, true>();
}
