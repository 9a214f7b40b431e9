// Simulation<Law, Stepper, Cell, Search>: the driver that composes the four policies.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "gdem/concepts.hpp"
#include "gdem/core/blow_up.hpp"
#include "gdem/core/contact_kinematics.hpp"
#include "gdem/core/minimum_image.hpp"
#include "gdem/core/pair_list.hpp"
#include "gdem/core/parallel.hpp"
#include "gdem/core/particles.hpp"
#include "gdem/io/archive.hpp"

namespace gdem {

namespace detail {
struct NoStorage {};
}  // namespace detail

/// The driver: owns the particle state, the pair list with its per-contact history and the
/// loops; the policies only compute.
///
/// One step:
///  1. `Stepper::predict` moves the discs (s += h^-1 dr, fluctuating motion m dv~/dt = F);
///  2. the cell advances h (a remap maps s_x += k s_y and forces a neighbour rebuild);
///  3. the search rebuilds the pair list if needed (positions are wrapped into [0,1)^2 then,
///     and contact history is carried over pair by pair);
///  4. contact forces: for each overlapping pair, the law gets the overlap, its rate and the
///     slip rate from v_rel = v~_j - v~_i + L r_ij - (R_i w_i + R_j w_j) t;
///  5. `Stepper::correct` finishes the step with the new forces;
///  6. the cell's stress-controlled components respond to the stress (contact + kinetic).
///
/// The fluctuating velocity obeys m dv~/dt = F with s' = h^-1 v~, that is
/// s'' = h^-1 (F/m - hdot s'): of the lab-frame equation s'' = h^-1 (F/m - 2 hdot s' -
/// hddot s) it drops -hdot s' - hddot s (the SLLOD term -L v~ and the cell's acceleration),
/// both tiny in quasi-static loading. The discs follow the affine field of the cell exactly
/// and feel only contact forces beyond it.
///
/// What the scene does not need does not exist: with a law that produces no torque the
/// discs have no angular state and no rotation is integrated; with an empty History the
/// driver stores no per-contact history; with a fixed cell no affine term is computed.
template <ContactLaw Law, Stepper Step, PeriodicCell Cell, NeighbourSearch Search>
class Simulation {
 public:
  static constexpr bool rotating = Law::produces_torque;
  static constexpr bool stores_history = !std::is_empty_v<typename Law::History>;
  using LawType = Law;
  using StepperType = Step;
  using CellType = Cell;
  using SearchType = Search;
  using ParticleState = Particles<rotating>;
  using History = typename Law::History;
  using HistoryStore = std::conditional_t<stores_history, std::vector<History>, detail::NoStorage>;

  Simulation(Law law, Cell cell, Search search, ParticleState particles, double dt)
      : law_(std::move(law)),
        cell_(std::move(cell)),
        search_(std::move(search)),
        p_(std::move(particles)),
        dt_(dt) {
    if (!(dt > 0.0)) throw std::invalid_argument("simulation: dt must be positive");
    restart();
  }

  /// Call after editing particles, law or cell from outside: rebuilds the pair list,
  /// re-evaluates forces (without advancing history) and re-initialises the stepper.
  /// A stepper that carries the jerk (`Step::wants_jerk`, Gear) gets it from a central
  /// difference of the forces along the current motion, r +- v dt + a dt^2/2 (the cell
  /// held still): starting it at zero would cost the scheme its order.
  void restart() {
    search_.invalidate();
    refresh_neighbours();
    compute_forces(0.0, cell_.h());
    Step::initialise(p_, step_data_, dt_);
    if constexpr (requires { Step::wants_jerk; }) start_jerk();
  }

  /// Sets the history of every listed pair to history_of(i, j) (a state carried over from
  /// another configuration or a file), then restarts.
  template <class F>
  void assign_history(F&& history_of) {
    static_assert(stores_history, "this contact law keeps no history to assign");
    for (std::size_t k = 0; k < pairs_.size(); ++k)
      history_[k] = history_of(pairs_.i[k], pairs_.j[k]);
    restart();
  }

  void step() {
    if (threads_ > 1) return step_in_team();
    Step::predict(p_, step_data_, dt_, cell_.h_inv());
    if constexpr (Cell::deforming) {
      if (const int k = cell_.predict(dt_); k != 0) {
        for (auto& s : p_.s) s.x() += k * s.y();
        search_.invalidate();
      }
    }
    refresh_neighbours();
    compute_forces(dt_, cell_.h());
    Step::correct(p_, step_data_, dt_, cell_.h_inv());
    if constexpr (Cell::deforming) cell_.correct(stress(), dt_);
    time_ += dt_;
    ++steps_;
  }

  void run(std::size_t n) {
    for (std::size_t k = 0; k < n; ++k) step();
  }

  /// Stress tensor sigma = (1/A) [sum_c f_c (x) l_c + sum_i m_i v~_i (x) v~_i], compression
  /// positive: f_c the force on j from i, l_c = r_j - r_i. The contact sum is accumulated
  /// while the forces are computed (at the positions the forces saw).
  Mat2 stress() const {
    Mat2 kin = Mat2::Zero();
    for (std::size_t i = 0; i < p_.size(); ++i) kin += p_.mass[i] * p_.v[i] * p_.v[i].transpose();
    return (contact_virial_ + kin) / cell_.area();
  }
  /// The contact part alone, sum_c f_c (x) l_c / A.
  Mat2 contact_stress() const { return contact_virial_ / cell_.area(); }

  /// Calls f(i, j, r_ij, force_on_i) for every force-carrying contact (fN > 0) of the last
  /// force evaluation; r_ij = r_j - r_i is the minimum-image branch vector.
  template <class F>
  void for_each_contact(F&& f) const {
    const Mat2& h = cell_.h();
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      if (pair_force_[k].isZero(0.0)) continue;
      const auto i = pairs_.i[k], j = pairs_.j[k];
      f(i, j, Vec2(h * (p_.s[j] - p_.s[i] + pairs_.shift[k])), pair_force_[k]);
    }
  }

  /// Visits every piece of dynamic state with an archive (io/archive.hpp): positions,
  /// velocities, forces, spins, the stepper's derivatives, the cell and the search with their
  /// rates and references, the pair list with its history, forces and masses, the virial.
  /// Loaded into a simulation built from the same particles and policies, a saved state
  /// continues the run bit for bit (checkpoints). A law's History is stored as its doubles.
  template <class Ar>
  void visit_state(Ar& ar) {
    ar("time", time_);
    ar("steps", steps_);
    ar("dt", dt_);
    ar("s", p_.s);
    ar("v", p_.v);
    ar("f", p_.f);
    if constexpr (rotating) {
      ar("omega", p_.angular.omega);
      ar("torque", p_.angular.torque);
      ar("dr", p_.angular.dr);
      ar("dtheta", p_.angular.dtheta);
    }
    io::visit_member(ar, "stepper", step_data_);
    io::visit_member(ar, "cell", cell_);
    io::visit_member(ar, "search", search_);
    ar.resizable("pair_i", pairs_.i);
    ar.resizable("pair_j", pairs_.j);
    ar.resizable("pair_shift", pairs_.shift);
    ar.resizable("pair_force", pair_force_);
    ar.resizable("pair_mass", pair_mass_);
    ar.resizable("pair_sqrt_mass", pair_sqrt_mass_);
    if constexpr (stores_history) {
      static_assert(std::is_trivially_copyable_v<History> && sizeof(History) % sizeof(double) == 0,
                    "a checkpointed History must be made of doubles");
      constexpr std::size_t per = sizeof(History) / sizeof(double);
      std::vector<double> flat(history_.size() * per);
      if (!flat.empty()) std::memcpy(flat.data(), history_.data(), flat.size() * sizeof(double));
      ar.resizable("history", flat);
      if constexpr (Ar::loading) {
        ar.require(flat.size() == pairs_.i.size() * per, "history", "must match the pair list");
        history_.resize(pairs_.i.size());
        if (!flat.empty())
          std::memcpy(static_cast<void*>(history_.data()), flat.data(),
                      flat.size() * sizeof(double));
      }
    }
    ar("contact_virial", contact_virial_);
    ar("deepest_ratio", deepest_.ratio);
    ar("deepest_i", deepest_.i);
    ar("deepest_j", deepest_.j);
    if constexpr (Ar::loading) {
      const std::size_t m = pairs_.i.size();
      ar.require(pairs_.j.size() == m && pairs_.shift.size() == m && pair_force_.size() == m &&
                     pair_mass_.size() == m && pair_sqrt_mass_.size() == m,
                 "pair_j", "the pair arrays must have the same length");
      for (std::size_t k = 0; k < m; ++k)
        ar.require(pairs_.i[k] < pairs_.j[k] && pairs_.j[k] < p_.size() &&
                       (k == 0 || pairs_.i[k - 1] < pairs_.i[k] ||
                        (pairs_.i[k - 1] == pairs_.i[k] && pairs_.j[k - 1] < pairs_.j[k])),
                   "pair_i",
                   "pair " + std::to_string(k) + " names discs out of range or out of order");
      ar.require(dt_ > 0.0, "dt", "must be positive");
    }
  }

  ParticleState& particles() { return p_; }
  const ParticleState& particles() const { return p_; }
  Cell& cell() { return cell_; }
  const Cell& cell() const { return cell_; }
  Law& law() { return law_; }
  const Law& law() const { return law_; }
  Search& search() { return search_; }
  const PairList& pairs() const { return pairs_; }
  const HistoryStore& history() const { return history_; }
  typename Step::template Data<rotating>& stepper_data() { return step_data_; }
  double dt() const { return dt_; }
  void set_dt(double dt) {
    if (!(dt > 0.0)) throw std::invalid_argument("simulation: dt must be positive");
    dt_ = dt;
  }
  double time() const { return time_; }

  /// Threads per step (OpenMP builds, `-fopenmp`; 1 otherwise): the steppers' per-disc loops
  /// and the contact loop split in fixed blocks (step_in_team). The trajectory depends on the
  /// count, never on timing: each thread sums a fixed block of the pair list and the blocks
  /// are added in order.
  void set_threads(int n) {
    if (n < 1) throw std::invalid_argument("simulation: threads must be at least 1");
    if (n > 1 && !parallel::available)
      throw std::invalid_argument("simulation: built without OpenMP, only 1 thread");
    threads_ = n;
  }
  int threads() const { return threads_; }

  /// The deepest contact of the last force evaluation: overlap / smaller radius, and its pair.
  struct DeepestContact {
    double ratio = 0.0;
    std::uint32_t i = 0, j = 0;
  };
  const DeepestContact& deepest_contact() const { return deepest_; }

  /// Throws BlowUp, saying what and where, if the state is no longer sound: a non-finite
  /// position, velocity or force, or an overlap deeper than `max_overlap` of the smaller
  /// radius (a time step too large for the stiffness, or a stress far beyond kN). O(N).
  void check_health(double max_overlap) const {
    for (std::size_t i = 0; i < p_.size(); ++i)
      if (!std::isfinite(p_.s[i].squaredNorm() + p_.v[i].squaredNorm() + p_.f[i].squaredNorm()))
        throw BlowUp("disc " + std::to_string(i) +
                     " has a non-finite position, velocity or force at step " +
                     std::to_string(steps_));
    if (deepest_.ratio > max_overlap) {
      std::ostringstream m;
      m << "discs " << deepest_.i << " and " << deepest_.j << " overlap by " << deepest_.ratio
        << " of the smaller radius (limit " << max_overlap << ") at step " << steps_;
      throw BlowUp(m.str());
    }
  }
  std::size_t steps() const { return steps_; }

 private:
  void refresh_neighbours() {
    if (!search_.needs_rebuild(p_.s, cell_.h())) return;
    for (auto& s : p_.s) s = Vec2(wrap_unit(s.x()), wrap_unit(s.y()));
    search_.build(p_.s, p_.radius, cell_.h(), new_pairs_);
    if constexpr (stores_history) {
      carry_over(pairs_, history_, new_pairs_, new_history_);
      std::swap(history_, new_history_);
    }
    std::swap(pairs_, new_pairs_);
    pair_mass_.resize(pairs_.size());
    pair_sqrt_mass_.resize(pairs_.size());
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      pair_mass_[k] = 1.0 / (p_.inv_mass[pairs_.i[k]] + p_.inv_mass[pairs_.j[k]]);
      pair_sqrt_mass_[k] = std::sqrt(pair_mass_[k]);
    }
    pair_force_.assign(pairs_.size(), Vec2::Zero());
  }

  // The jerk (and angular jerk) at the current state: a central difference of the forces at
  // r +- (v dt + a dt^2/2), w +- alpha dt, h +- L h dt, with the springs advanced by the
  // matching slip on a copy of the history.
  void start_jerk() {
    const std::size_t n = p_.size();
    const auto s0 = p_.s, v0 = p_.v, f0 = p_.f;
    const HistoryStore saved = history_;
    std::vector<Vec2> jerk(n, Vec2::Zero());
    [[maybe_unused]] std::vector<double> w0, t0, ang_jerk;
    if constexpr (rotating) {
      w0 = p_.angular.omega;
      t0 = p_.angular.torque;
      ang_jerk.assign(n, 0.0);
    }
    const Mat2 hi = cell_.h_inv();
    const Mat2 h_rate = cell_.velocity_gradient() * cell_.h();
    for (double e : {dt_, -dt_}) {
      for (std::size_t i = 0; i < n; ++i) {
        const Vec2 a = p_.inv_mass[i] * f0[i];
        const Vec2 dr = e * v0[i] + 0.5 * e * e * a;
        p_.s[i] = s0[i] + hi * dr;
        p_.v[i] = v0[i] + e * a;
        if constexpr (rotating) {
          const double alpha = p_.angular.inv_inertia[i] * t0[i];
          p_.angular.omega[i] = w0[i] + e * alpha;
          p_.angular.dr[i] = dr;
          p_.angular.dtheta[i] = e * w0[i] + 0.5 * e * e * alpha;
        }
      }
      compute_forces(e, cell_.h() + e * h_rate);
      history_ = saved;
      for (std::size_t i = 0; i < n; ++i) {
        jerk[i] += p_.inv_mass[i] * p_.f[i] / (2.0 * e);
        if constexpr (rotating)
          ang_jerk[i] += p_.angular.inv_inertia[i] * p_.angular.torque[i] / (2.0 * e);
      }
    }
    p_.s = s0;
    p_.v = v0;
    if constexpr (rotating) p_.angular.omega = w0;
    compute_forces(0.0, cell_.h());
    Step::set_jerk(step_data_, jerk, ang_jerk);
  }

  // Contact forces at the current positions in cell h. `step` is the time the springs
  // advance by (the step dt, or 0 to re-evaluate the current state: then no history is
  // written, not even erased); the affine part of the slip is step L r.
  //
  // With several threads (set_threads), thread t takes the t-th contiguous block of the pair
  // list and sums its forces, torques and virial into its own buffers; the buffers are then
  // added in thread order. The result depends on the thread count (the order of the sums)
  // and on nothing else: the same count gives the same trajectory, bit for bit.
  void compute_forces(double step, const Mat2& h) {
    const std::size_t n_pairs = pairs_.size();
    const Mat2 l = cell_.velocity_gradient();
    const bool advance = step != 0.0;
    if (threads_ == 1) {
      Accumulator acc{p_.f.data(), disc_torques(), p_.size()};
      acc.clear();
      contacts(0, n_pairs, step, h, l, advance, acc);
      if (acc.coincident) throw_coincident(acc.ci, acc.cj);
      contact_virial_ = acc.virial;
      deepest_ = acc.deepest;
      return;
    }
    prepare_team();
    GDEM_PRAGMA(omp parallel num_threads(threads_))
    forces_in_team(step, h, l, advance);
    finish_forces();
  }

  // One step with a team of threads: the steppers' per-disc loops are shared out in static
  // blocks (GDEM_FOR_EACH_DISC), the cell and the neighbour search run on one thread, the
  // contacts as in compute_forces. Exceptions are carried out of the team and rethrown.
  void step_in_team() {
    prepare_team();
    std::exception_ptr error;
    GDEM_PRAGMA(omp parallel num_threads(threads_)) {
      Step::predict(p_, step_data_, dt_, cell_.h_inv());
      GDEM_PRAGMA(omp single)
      try {
        if constexpr (Cell::deforming) {
          if (const int k = cell_.predict(dt_); k != 0) {
            for (auto& s : p_.s) s.x() += k * s.y();
            search_.invalidate();
          }
        }
        refresh_neighbours();
      } catch (...) {
        error = std::current_exception();
      }
      if (!error) {  // read by every thread after the single's barrier: all take one branch
        forces_in_team(dt_, cell_.h(), cell_.velocity_gradient(), true);
        Step::correct(p_, step_data_, dt_, cell_.h_inv());
      }
    }
    if (error) std::rethrow_exception(error);
    finish_forces();
    if constexpr (Cell::deforming) cell_.correct(stress(), dt_);
    time_ += dt_;
    ++steps_;
  }

  // Per-thread buffers for the contact sums, sized for the discs (no allocation once sized).
  void prepare_team() {
    buffers_.resize(std::size_t(threads_));
    accumulators_.clear();
    for (auto& b : buffers_) {
      b.f.resize(p_.size());
      if constexpr (rotating) b.torque.resize(p_.size());
      accumulators_.push_back(Accumulator{b.f.data(), torque_ptr(b.torque), p_.size()});
    }
  }

  // Run by every thread of a team: thread t sums the t-th contiguous block of the pair list
  // into its buffers; then the discs' forces are the buffers added in thread order.
  void forces_in_team(double step, const Mat2& h, const Mat2& l, bool advance) {
    const auto nt = std::size_t(parallel::team_size()), t = std::size_t(parallel::team_rank());
    const std::size_t n_pairs = pairs_.size();
    Accumulator& acc = accumulators_[t];
    acc.clear();
    contacts(n_pairs * t / nt, n_pairs * (t + 1) / nt, step, h, l, advance, acc);
    GDEM_PRAGMA(omp barrier)
    GDEM_FOR_EACH_DISC
    for (std::size_t i = 0; i < p_.size(); ++i) {
      Vec2 f = accumulators_[0].f[i];
      for (std::size_t u = 1; u < nt; ++u) f += accumulators_[u].f[i];
      p_.f[i] = f;
      if constexpr (rotating) {
        double m = accumulators_[0].torque[i];
        for (std::size_t u = 1; u < nt; ++u) m += accumulators_[u].torque[i];
        p_.angular.torque[i] = m;
      }
    }
  }

  // After a team's contacts: the virial and the deepest contact, in thread order.
  void finish_forces() {
    Mat2 virial = Mat2::Zero();
    DeepestContact deepest;
    for (const auto& a : accumulators_) {
      if (a.coincident) throw_coincident(a.ci, a.cj);
      virial += a.virial;
      if (a.deepest.ratio > deepest.ratio) deepest = a.deepest;
    }
    contact_virial_ = virial;
    deepest_ = deepest;
  }

  // Where one thread's contacts go: forces, torques (rotating scenes), virial, deepest
  // contact, and a coincident pair if one was met (thrown after the loop, outside threads).
  // It points into storage it does not own (the discs' arrays or a thread's buffers), so a
  // Simulation stays copyable; the pointers are set afresh before every use.
  using TorquePtr = std::conditional_t<rotating, double*, detail::NoStorage>;
  struct Accumulator {
    Vec2* f;
    [[no_unique_address]] TorquePtr torque;
    std::size_t n;
    Mat2 virial = Mat2::Zero();
    DeepestContact deepest{};
    bool coincident = false;
    std::size_t ci = 0, cj = 0;
    void clear() {
      std::fill(f, f + n, Vec2::Zero());
      if constexpr (rotating) std::fill(torque, torque + n, 0.0);
    }
  };
  template <class Torques>
  static TorquePtr torque_ptr([[maybe_unused]] Torques& t) {
    if constexpr (rotating)
      return t.data();
    else
      return {};
  }
  TorquePtr disc_torques() {
    if constexpr (rotating)
      return p_.angular.torque.data();
    else
      return {};
  }
  struct ThreadBuffer {
    std::vector<Vec2> f;
    std::conditional_t<rotating, std::vector<double>, detail::NoStorage> torque;
  };

  // The contacts of pairs [k0, k1) of the list, summed into `acc`.
  void contacts(std::size_t k0, std::size_t k1, double step, const Mat2& h,
                [[maybe_unused]] const Mat2& l, [[maybe_unused]] bool advance, Accumulator& acc) {
    Mat2 virial = Mat2::Zero();
    DeepestContact deepest;
    for (std::size_t k = k0; k < k1; ++k) {
      const auto i = pairs_.i[k], j = pairs_.j[k];
      const Vec2 r = h * (p_.s[j] - p_.s[i] + pairs_.shift[k]);
      const double d2 = r.squaredNorm();
      const double reach = p_.radius[i] + p_.radius[j];
      if (d2 >= reach * reach) {
        if constexpr (stores_history)
          if (advance) history_[k] = History{};
        pair_force_[k].setZero();
        continue;
      }
      if (!(d2 > 0.0)) {
        if (!acc.coincident) acc.coincident = true, acc.ci = i, acc.cj = j;
        continue;
      }
      const double d = std::sqrt(d2);
      const Vec2 n = r / d;
      if (const double ratio = (reach - d) / std::min(p_.radius[i], p_.radius[j]);
          ratio > deepest.ratio)
        deepest = {ratio, i, j};
      Vec2 v_rel = p_.v[j] - p_.v[i];
      if constexpr (Cell::deforming) v_rel += l * r;
      ContactKinematics kin{reach - d, -v_rel.dot(n), 0.0, pair_mass_[k]};
      kin.sqrt_reduced_mass = pair_sqrt_mass_[k];
      [[maybe_unused]] Vec2 t;
      if constexpr (rotating) {
        t = perp(n);
        const auto& a = p_.angular;
        kin.slip_rate = v_rel.dot(t) - (p_.radius[i] * a.omega[i] + p_.radius[j] * a.omega[j]);
        if (advance) {
          // Relative displacement over the step, projected on t at mid-step (midpoint rule
          // for the turning contact frame).
          Vec2 du = a.dr[j] - a.dr[i];
          if constexpr (Cell::deforming) du += step * (l * r);
          const Vec2 t_mid = perp((r - 0.5 * du).normalized());
          kin.slip = du.dot(t_mid) - (p_.radius[i] * a.dtheta[i] + p_.radius[j] * a.dtheta[j]);
        }
      }
      ContactForce c;
      if constexpr (stores_history) {
        History hist = history_[k];
        c = law_.evaluate(kin, hist);
        if (advance) history_[k] = hist;
      } else {
        History none{};
        c = law_.evaluate(kin, none);
      }
      Vec2 fi = -c.fn * n;
      if constexpr (rotating) {
        fi += c.ft * t;
        acc.torque[i] += p_.radius[i] * c.ft;
        acc.torque[j] += p_.radius[j] * c.ft;
      }
      acc.f[i] += fi;
      acc.f[j] -= fi;
      pair_force_[k] = fi;
      virial -= fi * r.transpose();
    }
    acc.virial = virial;
    acc.deepest = deepest;
  }

  [[noreturn]] static void throw_coincident(std::size_t i, std::size_t j) {
    std::ostringstream m;
    m << "discs " << i << " and " << j
      << " have the same position: the contact normal is undefined";
    throw std::runtime_error(m.str());
  }

  Law law_;
  Cell cell_;
  Search search_;
  ParticleState p_;
  typename Step::template Data<rotating> step_data_{};
  PairList pairs_, new_pairs_;
  [[no_unique_address]] HistoryStore history_{};
  [[no_unique_address]] HistoryStore new_history_{};
  std::vector<Vec2> pair_force_;
  std::vector<double> pair_mass_, pair_sqrt_mass_;  ///< m_ij and sqrt(m_ij) per list entry
  int threads_ = 1;
  std::vector<ThreadBuffer> buffers_;  ///< per-thread force sums (threads_ > 1)
  std::vector<Accumulator> accumulators_;
  Mat2 contact_virial_ = Mat2::Zero();
  DeepestContact deepest_;
  double dt_;
  double time_ = 0.0;
  std::size_t steps_ = 0;
};

}  // namespace gdem
