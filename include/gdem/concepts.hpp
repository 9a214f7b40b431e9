// The four policy contracts of gdem (contact law, stepper, periodic cell, neighbour search).
#pragma once

#include <concepts>
#include <type_traits>
#include <vector>

#include "gdem/core/contact_kinematics.hpp"
#include "gdem/core/pair_list.hpp"
#include "gdem/core/particles.hpp"
#include "gdem/core/simd.hpp"
#include "gdem/core/types.hpp"

namespace gdem {

// clang-format off

/// A contact law: the force between two touching discs. `L law; L::History hist;`
///
/// | expression                  | meaning                                                  |
/// |-----------------------------|----------------------------------------------------------|
/// | `L::History`                | per-contact state, default = fresh contact; empty if none |
/// | `L::produces_torque`        | true if ft can be non-zero: the scene then rotates       |
/// | `law.evaluate(kin, hist)`   | `ContactForce` for one step; advances `hist` by one step |
/// | `law.friction_coefficient()`| mu (0 if frictionless): sets the rattler rule            |
/// | `law.normal_stiffness()`    | kN (force / length): sets the stability limit of dt      |
///
/// The driver calls `evaluate` once per step, with the step's slip `kin.slip`, for every
/// touching pair, and keeps the result only while the discs overlap; it resets `hist` to
/// `History{}` as soon as they separate. The vectorised kernel (VectorisedLaw) evaluates
/// whole groups of pairs, touching or not, so such a law must return finite values for
/// overlap < 0 and never throw. To
/// re-evaluate forces without advancing time it passes a copy of the history and a zero
/// slip, so no law needs to know about it. Optional: `law.reads_slip_rate()`, false where
/// `evaluate` does not read `kin.slip_rate` (no tangential dashpot, zeta_t = 0): the driver may
/// then leave it 0 and skip the spins it is made of (without the member it always forms it).
template <class L>
concept ContactLaw =
    std::default_initializable<typename L::History> && std::copyable<typename L::History> &&
    requires(const L& law, const ContactKinematics& kin, typename L::History& hist) {
      { L::produces_torque } -> std::convertible_to<bool>;
      { law.evaluate(kin, hist) } -> std::same_as<ContactForce>;
      { law.friction_coefficient() } -> std::convertible_to<double>;
      { law.normal_stiffness() } -> std::convertible_to<double>;
    };

/// The history of a law (or a law's slot) for lane type T: `HistoryOf<T>` where the law has
/// one, else its History (a law written for one contact at a time).
template <class L, class T>
struct HistoryOf {
  using type = typename L::History;
};
template <class L, class T>
  requires requires { typename L::template HistoryOf<T>; }
struct HistoryOf<L, T> {
  using type = typename L::template HistoryOf<T>;
};
template <class L, class T>
using HistoryOfT = typename HistoryOf<L, T>::type;

/// Whether a law (or a law's tangential slot) reads the slip rate (see ContactLaw).
template <class L>
bool reads_slip_rate(const L& law) {
  if constexpr (requires { { law.reads_slip_rate() } -> std::convertible_to<bool>; })
    return law.reads_slip_rate();
  else
    return true;
}

/// A contact law the driver can evaluate simd::width contacts at a time (its fast path):
/// `L::template HistoryOf<T>` with History = HistoryOf<double> (made of T's, one per double of
/// History), and `evaluate` a template on the lane type T (double or simd::Doubles), written
/// with simd::select / min / max / sqrt instead of branches. Every lane is evaluated, touching
/// or not: a law must give finite results for any finite kinematics. A law that is not
/// vectorised still works, one contact at a time.
template <class L>
concept VectorisedLaw =
    ContactLaw<L> && requires(const L& law, const ContactKinematicsOf<simd::Doubles>& kin,
                              HistoryOfT<L, simd::Doubles>& hist) {
      requires std::same_as<typename L::History, HistoryOfT<L, double>>;
      requires sizeof(HistoryOfT<L, simd::Doubles>) == sizeof(typename L::History) * simd::width ||
                   std::is_empty_v<typename L::History>;
      { law.evaluate(kin, hist) } -> std::same_as<ContactForceOf<simd::Doubles>>;
    };

/// A time stepper (integrator) for the discs' fluctuating motion, m dv~/dt = F.
///
/// | expression                       | meaning                                             |
/// |----------------------------------|-----------------------------------------------------|
/// | `S::order`                       | global order on smooth problems (tested; see the    |
/// |                                  | convergence test for velocity-dependent forces)     |
/// | `S::template Data<rot>`          | the stepper's own per-disc arrays (higher           |
/// |                                  | derivatives)                                        |
/// | `S::initialise(p, d, dt)`        | after the first force evaluation, before the first  |
/// |                                  | step                                                |
/// | `S::predict(p, d, dt, h_inv, f, r)` | moves the discs r to t + dt (s += h^-1 dr); in a |
/// |                                  | rotating scene also stores dr and dtheta (below),   |
/// |                                  | from which the driver integrates the tangential     |
/// |                                  | slip; calls f(i) once disc i is moved, or f(i, g, m)|
/// |                                  | once the discs of a simd::Pairs4 group g are, shown |
/// |                                  | their new values m (simd::Moved4)                   |
/// | `S::correct(p, d, dt, h_inv, f, r)` | ends the step of the discs r with the new forces |
/// |                                  | p.f (and torques): calls f(i) before it reads disc  |
/// |                                  | i's force or torque                                 |
///
/// r is a DiscRange, all discs by default. Each disc's update reads and writes only that disc,
/// and a pass over r touches nothing of the discs outside it: one thread running steps as
/// waves (Simulation::set_wavefront) predicts and corrects the discs block by block, several
/// steps in flight at once, and in a team of threads (Simulation::set_threads) each thread
/// passes over its own block.
///
/// The hooks f (default `NoDiscHook`) let the driver fuse its own per-disc work into the stepper's
/// passes (packing the kernel's records after predict, gathering each disc's contact forces in
/// correct): one pass over the discs instead of two. A hook given to predict takes both forms, one
/// disc or a group of four: a pass that holds four discs' values in vectors shows them, and the
/// driver forms four records from them without reading the discs back. (A stepper may call a hook
/// in a pass of its own where its loops vectorise without it: the built-in steppers' vector passes
/// call `before` so, measured faster. The built-in steppers' passes are inlined into the driver
/// (`always_inline`): held by reference in a pass that the compiler keeps as a function of its own,
/// a hook's pointers are re-read after every store (the force sums took about a third more of a
/// Gear step, perf), and by value the record pack re-read what the frictionless pass had just
/// stored (docs/performance.md).) The passes are plain loops over r, with no barrier: the driver
/// places the barriers where it reads other discs. Rotations are integrated only when `p` is
/// `Particles<true>`. Optional: `S::wants_jerk` and `S::set_jerk(d, jerk, angular_jerk)` to be
/// started with the jerk (Gear); `S::increments_are_dt_velocity` true where the step's displacement
/// and rotation are exactly dr = dt v and dtheta = dt w of the velocities predict leaves (the
/// kick-drift steppers): predict then stores neither, and the contact kernel forms dt (v_j - v_i)
/// and dt w itself. Otherwise predict stores them in its own rotating data, `d.angular.dr` and
/// `d.angular.dtheta` (`StoresIncrements`): a scene whose stepper does not need them carries no
/// such arrays. It may leave them unwritten for the discs it shows in a group to a hook that
/// keeps them (`KeepsIncrements`: the driver's records, from which alone the kernel then reads
/// them). Also optional, `S::correct_predict(p, d, dt, h_inv, f, c, g, r)` with
/// `S::fuses_steps<rotating>` (`FusesSteps`): correct(f) of one step and predict(g) of the next as
/// one pass, the same result bit for bit, calling c with each disc's corrected velocity in between:
/// `c(i, v)` (a Vec2), or `c(i, group, v)` for the discs of a simd::Pairs4 group whose 2-vectors v
/// holds. The driver calls it between steps, in the scenes for which the stepper says it pays: a
/// deforming cell's team sums the kinetic stress that the cell's correct needs in c
/// (core/kinetic_stress.hpp); the cell moves after the pass, since predict's h^-1 is the one
/// correct used (only the cell's rates change in its correct).
template <class S, bool Rotating>
concept StepperFor = requires(Particles<Rotating>& p, typename S::template Data<Rotating>& d,
                              double dt, const Mat2& h_inv) {
  { S::order } -> std::convertible_to<int>;
  S::initialise(p, d, dt);
  S::predict(p, d, dt, h_inv, NoDiscHook{});
  S::correct(p, d, dt, h_inv, NoDiscHook{});
  S::predict(p, d, dt, h_inv, NoDiscHook{}, DiscRange{});
  S::correct(p, d, dt, h_inv, NoDiscHook{}, DiscRange{});
};
template <class S>
concept Stepper = StepperFor<S, false> && StepperFor<S, true>;
/// A stepper that runs one step's correct and the next step's predict as one pass, and says
/// that it pays in a scene that rotates or not (`S::fuses_steps<Rotating>`).
template <class S, bool Rotating>
concept FusesSteps = requires(Particles<Rotating>& p, typename S::template Data<Rotating>& d,
                              double dt, const Mat2& h_inv) {
  S::correct_predict(p, d, dt, h_inv, NoDiscHook{}, NoDiscHook{}, NoDiscHook{}, DiscRange{});
  requires S::template fuses_steps<Rotating>;
};
/// A stepper whose increments are dt times its velocities (see `S::increments_are_dt_velocity`).
template <class S>
concept IncrementsFromVelocity = requires { requires S::increments_are_dt_velocity; };
/// Where a stepper keeps the increments it predicted (one per disc, rotating scenes).
template <class S>
concept StoresIncrements = requires(typename S::template Data<true>& d) {
  { d.angular.dr.data() } -> std::same_as<Vec2*>;
  { d.angular.dtheta.data() } -> std::same_as<double*>;
};

/// A periodic cell: the 2x2 matrix h whose columns are the cell vectors.
///
/// | expression              | meaning                                                      |
/// |-------------------------|--------------------------------------------------------------|
/// | `C::deforming`          | false for a fixed cell: no affine field, no cell dynamics    |
/// | `c.h()`, `c.h_inv()`    | the cell matrix and its inverse                              |
/// | `c.area()`              | det h                                                        |
/// | `c.velocity_gradient()` | L = hdot h^-1 (zero for a fixed cell)                        |
/// | `c.predict(dt)`         | advances h to t + dt; returns k != 0 if it re-based the      |
/// |                         | lattice (a2 -= k a1, Lees-Edwards remap): the driver then    |
/// |                         | maps s_x += k s_y                                            |
/// | `c.correct(sigma, dt)`  | stress-controlled components respond to the internal stress |
/// |                         | (their rates: h and h^-1 change only in predict)             |
///
/// The driver runs a step's correct of the discs and the next step's predict as one pass
/// (FusesSteps) before the cell's correct, so the discs' predict reads the h^-1 that the
/// cell's correct would have left: a cell whose correct moves h breaks that.
///
/// Optional: `C::upper_triangular` true where h(1, 0) and L(1, 0) are zero at all times (the
/// cell's first side stays along x, as in LAMMPS's triclinic box): the contact kernel then
/// forms the branch vector and the affine velocity without them (`UpperTriangularCell`).
template <class C>
concept PeriodicCell = requires(C& c, const C& cc, const Mat2& sigma, double dt) {
  { C::deforming } -> std::convertible_to<bool>;
  { cc.h() } -> std::convertible_to<Mat2>;
  { cc.h_inv() } -> std::convertible_to<Mat2>;
  { cc.area() } -> std::convertible_to<double>;
  { cc.velocity_gradient() } -> std::convertible_to<Mat2>;
  { c.predict(dt) } -> std::convertible_to<int>;
  c.correct(sigma, dt);
};

/// A cell whose h and L have no (1, 0) component, ever (see `C::upper_triangular`).
template <class C>
concept UpperTriangularCell = requires {
  requires C::upper_triangular;
};

/// A neighbour search: produces the sorted half list of pairs that may touch (PairList: i < j,
/// sorted by i then j; the driver checks this after every build and throws std::logic_error
/// naming the first entry out of order, since its force sums and kernel rely on it).
///
/// | expression                      | meaning                                              |
/// |---------------------------------|------------------------------------------------------|
/// | `s.needs_rebuild(pos, h)`       | true if the current list may miss a contact          |
/// | `s.build(pos, radius, h, list)` | fills `list` with every pair closer than             |
/// |                                 | R_i + R_j + skin (positions already wrapped)         |
/// | `s.invalidate()`                | forces a rebuild (after a remap or a stage change)   |
/// | `s.skin()`                      | the extra range kept in the list (0: exact)          |
///
/// With a team of threads (Simulation::set_threads) every thread calls `needs_rebuild` at
/// once and must get the same answer (it is const: read-only, or share its work as
/// VerletList does, told the team's size by an optional `s.prepare_team(threads)`); `build`
/// runs on one thread. The driver's only barrier between the stepper's prediction and the
/// contacts is the one such a shared answer needs: a `needs_rebuild` that returns false must
/// return after every thread of the team has called it (a true answer is followed by the
/// driver's own barrier, then the rebuild). Optional: `s.needs_rebuild(pos, h, begin, end)`,
/// the same test for discs [begin, end) alone (true for every block where the whole test
/// would be true for the list or the cell as a whole): in a team stepping one step at a time
/// the driver calls it instead, each thread with the block of discs it has just moved, and
/// every thread must get the answer for the whole. With it, `s.block_past_limit(pos, h,
/// begin, end)`, the answer for those discs alone with no exchange between threads, lets
/// steps run as waves (Simulation::set_wavefront, on one thread or a team of two).
/// Optional: `s.note_step(step)`, told the driver's step count before each build (VerletList
/// chooses its inner skin from the lists' lives).
template <class S>
concept NeighbourSearch = requires(S& s, const S& cs, const std::vector<Vec2>& pos,
                                   const std::vector<double>& radius, const Mat2& h,
                                   PairList& list) {
  { s.needs_rebuild(pos, h) } -> std::convertible_to<bool>;
  s.build(pos, radius, h, list);
  s.invalidate();
  { cs.skin() } -> std::convertible_to<double>;
};

// clang-format on

}  // namespace gdem
