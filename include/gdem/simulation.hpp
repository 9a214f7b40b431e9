// Simulation<Law, Stepper, Cell, Search>: the driver that composes the four policies.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "gdem/concepts.hpp"
#include "gdem/core/blow_up.hpp"
#include "gdem/core/contact_kinematics.hpp"
#include "gdem/core/kinetic_stress.hpp"
#include "gdem/core/minimum_image.hpp"
#include "gdem/core/pair_list.hpp"
#include "gdem/core/parallel.hpp"
#include "gdem/core/particles.hpp"
#include "gdem/core/simd.hpp"
#include "gdem/io/archive.hpp"

namespace gdem {

namespace detail {
struct NoStorage {};
}  // namespace detail

/// Whether a search tests a block of discs for a rebuild (`needs_rebuild(s, h, begin, end)`,
/// a team's answer for the whole, and `block_past_limit(s, h, begin, end)`, the block's alone:
/// gdem::NeighbourSearch): the Verlet list.
template <class Search>
concept tests_blocks = requires(const Search& q, const std::vector<Vec2>& s, const Mat2& h) {
  { q.needs_rebuild(s, h, std::size_t{}, std::size_t{}) } -> std::convertible_to<bool>;
  { q.block_past_limit(s, h, std::size_t{}, std::size_t{}) } -> std::convertible_to<bool>;
};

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
/// driver stores no per-contact history; with a fixed cell no affine term is computed, and
/// the contact virial is summed only when the stress is asked for (contact_virial).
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
  /// Whether one thread can run steps as waves (set_wavefront): a cell without dynamics and a
  /// search that tests a block of discs for a rebuild (the Verlet list).
  static constexpr bool wavefronts = !Cell::deforming && tests_blocks<Search>;
  /// Whether the kernel sums the contact virial at every force evaluation: where the cell's
  /// dynamics read the stress every step (contact_virial).
  static constexpr bool sums_virial = Cell::deforming;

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
    if constexpr (rotating && !increments_from_velocity) {  // (read by the records from here)
      step_data_.angular.dr.resize(p_.size(), Vec2::Zero());
      step_data_.angular.dtheta.resize(p_.size(), 0.0);
    }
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

  void step() { run(1); }

  /// n steps (with a team of threads, one team for all n: no fork and join per step).
  void run(std::size_t n) {
    prepare_team();
    prepare_gather();
    std::exception_ptr error;
    if (!in_team()) {
      steps_in_team(n, error);  // the calling thread is a team of one
    } else {
      GDEM_PRAGMA(omp parallel num_threads(threads_))
      steps_in_team(n, error);
    }
    if (error) std::rethrow_exception(error);
    if (coincident_in_team(team_)) finish_forces(team_);  // (throws)
  }

  /// Stress tensor sigma = (1/A) [sum_c f_c (x) l_c + sum_i m_i v~_i (x) v~_i], compression
  /// positive: f_c the force on j from i, l_c = r_j - r_i, of the last force evaluation
  /// (contact_virial); the kinetic sum is KineticStress's, the same bits as a deforming cell's
  /// team forms for the cell's correct.
  Mat2 stress() const { return (contact_virial() + KineticStress::of(p_)) / cell_.area(); }
  /// The contact part alone, sum_c f_c (x) l_c / A.
  Mat2 contact_stress() const { return contact_virial() / cell_.area(); }
  /// sum_c f_c (x) l_c. A deforming cell's kernel sums it at every evaluation, at the positions
  /// the forces saw, since the cell's correct reads it (sums_virial). A fixed cell's step
  /// never reads it, so its kernel does not sum it: it is summed here, when asked (O(pairs)),
  /// from the pairs' stored forces and the present branch vectors. Those are the positions
  /// the forces saw for the kick-drift steppers, whose correct moves only velocities; Gear's
  /// corrector moves the positions after the forces by a little (measure_test: 1.2e-5 of the
  /// virial in a rattling sample whose stiffest contacts have omega dt = 0.16).
  Mat2 contact_virial() const {
    if constexpr (sums_virial) {
      return contact_virial_;
    } else {
      Mat2 v = Mat2::Zero();
      for_each_contact([&](auto, auto, const Vec2& l, const Vec2& f) { v -= f * l.transpose(); });
      return v;
    }
  }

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
  /// rates and references, the pair list with its history, forces and masses, a deforming cell's
  /// virial. Loaded into a simulation built from the same particles and policies, a saved state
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
    }
    io::visit_member(ar, "stepper", step_data_);
    io::visit_member(ar, "cell", cell_);
    io::visit_member(ar, "search", search_);
    ar.resizable("pair_i", pairs_.i);
    ar.resizable("pair_j", pairs_.j);
    ar.resizable("pair_shift", pairs_.shift);
    if constexpr (Ar::loading) {
      ar.resizable("pair_force", pair_force_);  // (prepare_gather appends the zero entry)
    } else {
      const std::size_t m = std::min(pair_force_.size(), pairs_.i.size());  // (not the zero)
      ar.resizable("pair_force",
                   std::vector<Vec2>(pair_force_.begin(), pair_force_.begin() + std::ptrdiff_t(m)));
    }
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
    if constexpr (sums_virial) ar("contact_virial", contact_virial_);
    ar("deepest_ratio", deepest_.ratio);
    ar("deepest_i", deepest_.i);
    ar("deepest_j", deepest_.j);
    if constexpr (Ar::loading) {
      gather_.valid = false;
      const std::size_t m = pairs_.i.size();
      ar.require(pairs_.j.size() == m && pairs_.shift.size() == m && pair_force_.size() == m &&
                     pair_mass_.size() == m && pair_sqrt_mass_.size() == m,
                 "pair_j", "the pair arrays must have the same length");
      for (std::size_t k = 0; k < m; ++k)
        ar.require(unit_image(pairs_.shift[k]), "pair_shift",
                   "pair " + std::to_string(k) + " has an image shift outside {-1, 0, 1}");
      for (std::size_t k = 0; k < m; ++k)
        ar.require(in_half_list_order(pairs_, k, p_.size()), "pair_i",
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
  const Search& search() const { return search_; }
  const PairList& pairs() const { return pairs_; }
  /// The most discs an entry of the pair list spans in the arrays (j - i, from the list's
  /// latest build): what a wave's step trails the one before by, with a block.
  std::uint32_t widest_entry() const { return gather_.widest; }
  /// From this many discs on, a step one at a time sums each disc's forces in fixed slots:
  /// its first gather_slots entries as i and as j, an empty slot reading a zero entry, and
  /// only the rest in loops (which then rarely run). The same sums bit for bit as the loops
  /// over its entries alone. The loops' exits, which each disc's entry counts set (3, 4 or 5
  /// entries for 91 % of the discs in the A-0 packing, the split between i and j as varied),
  /// are predicted in a small sample, whose sequence of counts the branch predictor learns
  /// from step to step, not in a large one. Same-run A/B, the A-0 packing tiled, one step at a
  /// time, the slots against the loops (docs/performance.md, "Force sums in fixed slots"):
  /// one thread 1.43-1.53x at 20164 discs (1 x 4, a strip whose rows do not repeat), 1.59x at
  /// 45369 (1 x 9), 1.24x at 20164 tiled 2 x 2, 0.93-0.95x at 5041 to 15123; a team of two
  /// 1.37x and 1.49x at 20164 and 45369, 0.96-0.98x below; a sheared cell 1.44-1.49x at 20164
  /// and 45369. Waves keep the loops: a level's exits are predicted from the level before,
  /// which passed the same discs a little earlier (the slots there ran 0.93-0.98x).
  static constexpr std::size_t fixed_slots_min = large_sample / 2;
  /// Entries of each kind that the fixed slots hold: 4 hold all of 99.6 % of the discs' in the
  /// A-0 packing (2.05 of each kind on average, at most 6).
  static constexpr std::uint32_t gather_slots = 4;
  /// Whether a step one at a time sums the forces in fixed slots (fixed_slots_min).
  bool fixed_slot_sums() const { return !gather_.slot_j.empty(); }
  const HistoryStore& history() const { return history_; }
  typename Step::template Data<rotating>& stepper_data() { return step_data_; }
  double dt() const { return dt_; }
  void set_dt(double dt) {
    if (!(dt > 0.0)) throw std::invalid_argument("simulation: dt must be positive");
    dt_ = dt;
  }
  double time() const { return time_; }

  /// Threads per step (OpenMP builds, `-fopenmp`; 1 otherwise): each thread moves its own
  /// block of the discs and evaluates its own block of the pair list (steps_in_team). The
  /// blocks are sized by the threads' measured speeds (disc_split, entry_split), so a thread
  /// on a slower or busier CPU gets less. The trajectory never depends on timing: every
  /// disc's update reads and writes only that disc, each disc's force is gathered from its
  /// entries in list order, every entry is evaluated in the same lane group, and a deforming cell's
  /// virial is the sum, in list order, of fixed chunks' sums: the trajectory, the cell's too, is
  /// the same for any thread count and any split, bit for bit. Put the discs in spatial order
  /// (protocol::spatial_order) first: a team shares only the discs at the edges of its blocks
  /// then.
  void set_threads(int n) {
    if (n < 1) throw std::invalid_argument("simulation: threads must be at least 1");
    if (n > 1 && !parallel::available)
      throw std::invalid_argument("simulation: built without OpenMP, only 1 thread");
    threads_ = n;
  }
  int threads() const { return threads_; }
  /// A team's split of the discs and of the pair list among its threads, as shares (for a
  /// team of threads() threads; parallel::Balance). They follow the threads' speeds unless
  /// fixed (`set_shares(..., false)`, shares of a team of threads() threads).
  parallel::Balance& disc_split() { return disc_split_; }
  const parallel::Balance& disc_split() const { return disc_split_; }
  parallel::Balance& entry_split() { return entry_split_; }
  const parallel::Balance& entry_split() const { return entry_split_; }

  /// Steps in flight at once on one thread: rounds of `levels` steps, each sweeping the
  /// discs block by block a little behind the step before, so that a large sample is read
  /// from memory once per round rather than once per step (steps_in_waves). The trajectory is
  /// the same bit for bit. It pays once the state outgrows the caches and the discs are in
  /// spatial order (each disc's neighbours near it in the arrays: protocol::spatial_order):
  /// a round holds about `levels` times the discs that the list's widest entry and a block
  /// (wave_block) span. 0 or 1: one step at a time; `automatic` (the default): one at a time below
  /// wave_trial_min (16384) discs (the state near enough in the caches), from wave_min (65536)
  /// on as many as keep about 65000 discs in a round, 2 to 40 (30 at N = 80656, 17 at 5·10⁵, 13
  /// at 10⁶ in the A-0 packing tiled), and between the two whichever of the two is faster, timed
  /// (WaveTrial: there it depends on the sample); one at a time where the list's entries span
  /// too much of the arrays (a mixed order): README, Scaling. Only where
  /// `wavefronts` (a fixed cell and the Verlet list). A team of two runs rounds too, each
  /// thread sweeping its half of the discs (wave_pair), automatically from team_wave_min
  /// (131072) discs on, with at most 12 steps and about 50000 discs a round per thread
  /// (team_wave_in_flight); a larger team steps one at a time.
  static constexpr std::size_t automatic = std::size_t(-1);
  /// One thread runs waves from this many discs on (the automatic choice, wave_levels). Same-run
  /// A/B of the automatic waves against one step at a time, A-0 tiled, 6 alternations
  /// (2026-12-24): at N = 45369 0.897 and 0.908 on CPUs 0 and 1, Gear 0.885; at 80656 1.190,
  /// Gear 1.295. Waves had paid at 45369 until the spatial order's rows became shorter from
  /// gdem::large_sample on (protocol::row_height), which made the steps one at a time there
  /// 1.5x faster (13.4 against 19.8-20.6 ns per particle-step).
  static constexpr std::size_t wave_min = 2 * large_sample;
  /// From this many discs on, up to wave_min, one thread's automatic choice times rounds of
  /// waves against the same steps one at a time and takes the faster (WaveTrial). Which wins
  /// there depends on the sample, not only on N. Same binary, CPU 1, ns per particle-step
  /// (2026-12-24; docs/performance.md, "Samples whose rows do not repeat"): the A-0 packing
  /// tiled 3 x 3 (45369 discs) 10.4-11.8 one at a time against 12.7-12.9 with 12 steps in
  /// flight; tiled 1 x 9, a strip one copy wide whose rows do not repeat as a tiled square's
  /// do (a sample prepared at that size is more like it), 18.7-19.8 against 13.2 (17.9 once);
  /// 1 x 4 (20164) 15.7-18.9 against 12.2-13.1. At 1 x 3 (15123) one at a time ran as at 5041.
  /// (Those strips' cost one at a time was the force sums' loop exits: since the sums take
  /// fixed slots from fixed_slots_min on, one at a time and waves run about alike there, one at
  /// a time 1.01-1.06x at 3 x 3, 1 x 9 and 1 x 13, so the trial still decides.)
  static constexpr std::size_t wave_trial_min = large_sample / 2;
  /// Runs of each way that the trial times before it chooses (WaveTrial): a round as waves,
  /// or wave_trial_burst rounds' steps one at a time.
  static constexpr std::size_t wave_trial_rounds = 4, wave_trial_burst = 4;
  /// Discs per block of a wave: the first level predicts this many at a time, and the levels
  /// after it follow in steps of about as many. Each visit of a level costs a kernel call, a
  /// search, a force-sum loop, a pass and a rebuild test, so small blocks pay that often:
  /// 1024 ran 1.04-1.07x faster than 256 from N = 45369 to 988036, Gear and frictionless
  /// 1.03-1.11x (2048 alike, 4096 slower; docs/performance.md, "Waves: larger blocks").
  static constexpr std::size_t wave_block = 1024;
  /// Entries per chunk of the pair list whose virial (a deforming cell's) is summed on its own
  /// (a few groups of lanes). A team's blocks of the list (entry_split) are whole chunks: every
  /// entry is then evaluated in the same lane group, or the same scalar tail, as by one thread
  /// (with AVX-512 a lane's 1/sqrt is not the scalar one), and every chunk's virial is summed whole
  /// by one thread. A chunk is also the finest balance, and the unit a wave's kernel waits on.
  static constexpr std::size_t virial_chunk = 128;
  static_assert(virial_chunk % simd::width == 0);
  void set_wavefront(std::size_t levels) {
    if (levels > 1 && levels != automatic && !wavefronts)
      throw std::invalid_argument(
          "simulation: waves need a fixed cell and a search with a block rebuild test");
    wave_setting_ = levels;
  }
  std::size_t wavefront() const { return wave_setting_; }
  /// The steps in flight that a run of one thread, or of two, uses now (the setting, or what
  /// `automatic` chooses for this many discs; 1 where waves cannot run).
  std::size_t wave_levels() const {
    if (!wavefronts || threads_ > 2) return 1;  // (a larger team steps one at a time)
    if (wave_setting_ == automatic) return automatic_levels(p_.size(), gather_.widest, threads_);
    return std::max<std::size_t>(wave_setting_, 1);
  }
  /// The automatic choice for n discs whose list's widest entry spans `widest` discs, run by
  /// `threads` threads: one thread one step at a time below wave_trial_min discs, a team of
  /// two below team_wave_min, a larger team always; above, as many steps as keep about
  /// wave_in_flight discs in a round (a team of two: team_wave_in_flight a thread), each step
  /// trailing the one before by the widest entry and a block, at most wave_max_levels (a team
  /// of two: team_wave_max_levels); one at a time where fewer than 2 fit (a list whose
  /// entries span much of the arrays, as in a mixed order).
  static std::size_t automatic_levels(std::size_t n, std::uint32_t widest, int threads) {
    if (threads > 2) return 1;
    const bool two = threads == 2;
    // (a team of two steps one at a time further up: each thread's half in its own caches)
    if (n < (two ? team_wave_min : wave_trial_min)) return 1;
    const std::size_t levels =
        (two ? team_wave_in_flight : wave_in_flight) / (std::size_t(widest) + wave_block);
    return levels < 2 ? 1 : std::min(levels, two ? team_wave_max_levels : wave_max_levels);
  }
  /// Rounds run as waves, and rounds undone and stepped one by one (a rebuild of the list, or
  /// a pair with no normal, met by one of their steps), since construction.
  /// `stepped`: rounds that the automatic choice stepped one at a time (their steps, in rounds'
  /// worth), in its trial or as its choice (WaveTrial).
  struct WaveCounts {
    std::size_t rounds = 0, undone = 0, stepped = 0;
  };
  const WaveCounts& wave_counts() const { return wave_counts_; }

  /// The deepest contact of the last force evaluation: overlap / smaller radius, and its pair.
  struct DeepestContact {
    double ratio = 0.0;
    std::uint32_t i = 0, j = 0;
  };
  const DeepestContact& deepest_contact() const { return deepest_; }

  /// Whether the lane group of list entries k, ..., k + simd::width - 1 names discs i that lie
  /// within simd::width consecutive discs of n, the window inside the arrays. With AVX-512 the
  /// kernel then takes their state from the disc arrays by permutation (simd::Window8), and
  /// transposes their records otherwise.
  static bool windowed_group(const std::uint32_t* pi, std::size_t k, std::size_t n) {
    return pi[k + simd::width - 1] - pi[k] < simd::width && pi[k] + simd::width <= n;
  }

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
    if (search_.needs_rebuild(p_.s, cell_.h())) rebuild_neighbours();
  }
  void rebuild_neighbours() {
    if (steps_ > built_at_) list_life_ = steps_ - built_at_;
    built_at_ = steps_;
    for (auto& s : p_.s) s = Vec2(wrap_unit(s.x()), wrap_unit(s.y()));
    if constexpr (requires { search_.note_step(steps_); }) search_.note_step(steps_);
    if constexpr (stores_history) {  // (the old list names the history to carry over)
      search_.build(p_.s, p_.radius, cell_.h(), new_pairs_);
      carry_over(pairs_, history_, new_pairs_, new_history_);
      std::swap(history_, new_history_);
      std::swap(pairs_, new_pairs_);
    } else {
      gather_.valid = false;  // (the list is rebuilt in place: a search that throws leaves
                              // no index into it behind)
      search_.build(p_.s, p_.radius, cell_.h(), pairs_);
    }
    pair_mass_.resize(pairs_.size());
    pair_sqrt_mass_.resize(pairs_.size());
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      pair_mass_[k] = 1.0 / (p_.inv_mass[pairs_.i[k]] + p_.inv_mass[pairs_.j[k]]);
      pair_sqrt_mass_[k] = std::sqrt(pair_mass_[k]);
    }
    pair_force_.assign(pairs_.size(), Vec2::Zero());
    gather_.valid = false;
    prepare_gather();
    if constexpr (packed_records) {
      records_.resize(p_.size());
      const RecordPack pack = record_pack();
      for (std::size_t i = 0; i < p_.size(); ++i) pack.rewrapped(i);  // (positions wrapped)
    }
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
          if constexpr (!increments_from_velocity) {
            step_data_.angular.dr[i] = dr;
            step_data_.angular.dtheta[i] = e * w0[i] + 0.5 * e * e * alpha;
          }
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
  // written, not even erased); the affine part of the slip is step L r. One thread or a
  // team (set_threads), the same phases (forces_in_team): the records, the pairs' forces,
  // then each disc's sum of them, in list order.
  void compute_forces(double step, const Mat2& h) {
    const Mat2 l = cell_.velocity_gradient();
    const bool advance = step != 0.0;
    prepare_team();
    prepare_gather();
    if (!in_team()) {
      forces_in_team(step, h, l, advance);  // the calling thread is a team of one
    } else {
      GDEM_PRAGMA(omp parallel num_threads(threads_))
      forces_in_team(step, h, l, advance);
    }
    finish_forces(team_);
  }

  // Whether the steps go to a team of their own: with several threads, and also with one when
  // the caller is itself in a parallel region (several simulations side by side in an OpenMP
  // loop): the work-sharing loops of the steppers and the search would otherwise bind to the
  // caller's team. (One thread outside any region runs the same loops without a team: a
  // region of one costs about 10 % here.)
  bool in_team() const { return threads_ > 1 || parallel::in_parallel(); }

  // n steps, run by every thread of a team (or by the calling thread alone, outside any
  // parallel region: a work-sharing loop then runs whole, a `single` at once, and a barrier
  // binds to nothing). The steppers' passes have no closing barrier (gdem::Stepper) and carry
  // the driver's per-disc work: predict packs each disc's record (RecordPack), correct first
  // gathers each disc's force and torque from the pair list (ForceGather). Each pass reads
  // and writes only its thread's static block of discs, so a step with a fixed cell has two
  // barriers: the search's rebuild test (VerletList's displacement check shares out its max)
  // and the end of the contacts. The cell's updates and a rebuild run on one thread (after a
  // barrier: they read every disc). Exceptions are carried out of the team and rethrown; the
  // threads leave the loop together (the flags are read after barriers). One thread whose
  // wave_levels() exceed 1 runs the steps as waves instead (steps_in_waves), which step one
  // by one through here (`waves` false) where a round does not pay or is undone.
  void steps_in_team(std::size_t n, std::exception_ptr& error, bool waves = true) {
    const auto team = std::size_t(parallel::team_size()), t = std::size_t(parallel::team_rank());
    if (t == 0) team_ = team;
    if constexpr (wavefronts)
      if (waves && team <= 2 && wave_levels() > 1) return steps_in_waves(n, error);
    // Each thread's blocks of discs and of entries (Balance): the discs' from one step's
    // correct to the next one's rebuild test, the entries' for one step's contacts. Both
    // splits move only while the team is at the contacts' barrier (`update` by its last
    // thread), after every thread has left its blocks of the step before.
    const auto mine = [&] {
      const std::size_t n = p_.size();
      return DiscRange{disc_split_.start(t, team, n, disc_align),
                       disc_split_.start(t + 1, team, n, disc_align)};
    };
    DiscRange discs = mine();
    const auto team_clock = [team] { return team > 1 ? parallel::ticks() : 0; };  // (a team's only)
    std::uint64_t busy = 0;  // (this thread's ticks in its discs' passes since the contacts)
    bool predicted = false;  // (by the step before, with its correct: fused_steps)
    for (std::size_t k = 0; k < n; ++k) {
      std::uint64_t t0 = team_clock();
      if (!predicted) Step::predict(p_, step_data_, dt_, cell_.h_inv(), record_pack(), discs);
      busy += team_clock() - t0;
      disc_split_.note(t, busy);
      busy = 0;
      if constexpr (Cell::deforming) {
        GDEM_PRAGMA(omp barrier)
        GDEM_PRAGMA(omp single)
        try {
          if (const int m = cell_.predict(dt_); m != 0) {
            for (auto& s : p_.s) s.x() += m * s.y();
            search_.invalidate();
          }
        } catch (...) {
          error = std::current_exception();
        }
        if (error) break;
      }
      if (needs_rebuild_in_team(discs)) {  // the same answer on every thread
        GDEM_PRAGMA(omp barrier)           // (the test need not have waited)
        GDEM_PRAGMA(omp single)
        try {
          rebuild_neighbours();
        } catch (...) {
          error = std::current_exception();
        }
        if (error) break;
      }
      t0 = team_clock();
      const std::size_t m = pairs_.size();
      contacts(entry_split_.start(t, team, m, virial_chunk),
               entry_split_.start(t + 1, team, m, virial_chunk), dt_, cell_.h(),
               cell_.velocity_gradient(), true, sums_[t]);
      entry_split_.note(t, team_clock() - t0);
      team_barrier_.wait([this] {
        disc_split_.update();
        entry_split_.update();
      });
      if (coincident_in_team(team)) break;  // (thrown by run)
      discs = mine();
      // (the gather's pointers taken after this step's rebuild, if there was one)
      t0 = team_clock();
      predicted = false;
      with_force_gather([&](const auto& gather) __attribute__((always_inline)) {
        if constexpr (fused_steps)
          if (k + 1 < n) {  // (the next step's predict with this one's correct)
            auto corrected = kinetic_adder();
            Step::correct_predict(p_, step_data_, dt_, cell_.h_inv(), gather, corrected,
                                  record_pack(), discs);
            if constexpr (Cell::deforming) corrected.finish();
            predicted = true;
          }
        if (!predicted) {
          Step::correct(p_, step_data_, dt_, cell_.h_inv(), gather, discs);
          if constexpr (Cell::deforming) KineticStress::add(p_, discs, kinetic_.data());
        }
      });
      busy = team_clock() - t0;
      if constexpr (Cell::deforming) {
        GDEM_PRAGMA(omp barrier)
        GDEM_PRAGMA(omp single)
        try {
          finish_forces(team);
          cell_.correct((contact_virial_ + KineticStress::total(kinetic_.data(), kinetic_.size())) /
                            cell_.area(),
                        dt_);
          time_ += dt_;
          ++steps_;
        } catch (...) {
          error = std::current_exception();
        }
        if (error) break;
      } else {
        // nothing the team reads next: no barrier (the next step's contacts, which write the
        // sums again, come after the rebuild test's barrier)
        GDEM_PRAGMA(omp single nowait) {
          finish_forces(team);  // (no coincident pair: it does not throw)
          time_ += dt_;
          ++steps_;
        }
      }
    }
  }
  // Whether a step's correct and the next one's predict run as one pass (gdem::FusesSteps):
  // one pass reads and writes each disc's values once instead of twice. A deforming cell's
  // correct then follows the pass, its predict as before the next step's rebuild test: the
  // discs' predict reads only h^-1, which the cell's correct leaves as it was (it moves only
  // the rates, gdem::PeriodicCell), and the cell's correct reads the kinetic stress of the
  // corrected velocities, which the pass sums (kinetic_adder).
  static constexpr bool fused_steps = FusesSteps<Step, rotating>;
  // The hook that sees the corrected velocities in the fused pass: a deforming cell's team
  // sums the kinetic stress there (each thread its own chunks).
  auto kinetic_adder() {
    if constexpr (Cell::deforming)
      return KineticStress::Adder(p_.mass.data(), kinetic_.data());
    else
      return NoDiscHook{};
  }
  // Discs per thread's block are multiples of this (no cache line of the discs' arrays, nor
  // of their records, is written by two threads; a deforming cell's team sums the kinetic
  // stress in whole chunks).
  static constexpr std::size_t disc_align = Cell::deforming ? KineticStress::chunk : 8;
  // The rebuild test of a team's step, each thread's own discs where the search tests blocks
  // (they are the discs it has just moved), every disc otherwise.
  bool needs_rebuild_in_team(DiscRange discs) const {
    if constexpr (tests_blocks<Search>)
      return search_.needs_rebuild(p_.s, cell_.h(), discs.begin, discs.end_of(p_.size()));
    else
      return search_.needs_rebuild(p_.s, cell_.h());
  }

  // n steps of one thread in a fixed cell as waves (set_wavefront): rounds of `levels` steps
  // in flight at once, each step a level that sweeps the discs block by block a little
  // behind the one before it, so that a round reads the state from beyond the caches once
  // instead of once per step. Each level's work on a disc waits only for what that disc's
  // plain step waits for:
  //  - its predict, for the level before to have corrected it (where the stepper fuses a
  //    step's correct with the next one's predict, fused_steps, one pass does both: a level
  //    after the first is predicted as the level before corrects);
  //  - the kernel's chunk of entries, for both ends of all its entries to be predicted
  //    (chunk_reach: the list is sorted by i with i < j, so a prefix maximum of j);
  //  - its correct, for the kernel to have passed its entries as i (its entries as j are
  //    those of discs i before it: earlier in the list) and for its predict.
  // A level's kernel overwrites an entry's force only once the level before has corrected
  // both discs (their predict waited for it), and it reads a disc before the next level
  // predicts it again (that waits for this level's correct). Every disc and entry thus goes
  // through the same operations, in the same order, on the same values as in steps_in_team
  // with one thread, and the deepest contacts are the last level's (a fixed cell's kernel
  // sums no virial):
  // the trajectory is the same bit for bit. The rebuild test runs on each block as it is
  // predicted; where a level would rebuild the list (or meets a pair with no normal), the
  // round is undone (the state saved at its start) and its steps run one by one.
  struct WaveExchange;  // (below, with the rounds' other state)
  void steps_in_waves(std::size_t n, std::exception_ptr& error) {
    const auto team = std::size_t(parallel::team_size()), t = std::size_t(parallel::team_rank());
    // (the step this run started from: steps_ itself moves on while a team's thread may
    // still read it, but every thread counts `done` alike)
    const std::size_t first = steps_;
    try {
      for (std::size_t done = 0; done < n;) {
        const std::size_t levels = std::min(wave_levels(), n - done);
        // (a round pays where the list lasts: one undone by a rebuild is lost work. Its life
        // is the longer of the last list's and the present one's age: a calm sample's list,
        // built once after a short-lived one, may never be rebuilt. Every thread of a team
        // decides alike: the list, its life and its build's step change only in a team's
        // step, before its barriers)
        const std::size_t now = first + done, age = now > built_at_ ? now - built_at_ : 0;
        const bool lasting = std::max(list_life_, age) >= wave_patience * levels;
        // (below wave_min one thread's automatic choice times whole rounds both ways)
        const bool timed = team == 1 && lasting && levels > 1 && levels == wave_levels() &&
                           wave_setting_ == automatic && p_.size() < wave_min;
        const bool waves = !timed || trial_.waves_next();
        // (one at a time, several rounds' steps in one run: a run's first predict and last
        // correct are passes of their own, which in runs of one round's steps cost about 5 %)
        const std::size_t steps =
            waves ? levels : std::min(n - done, levels * trial_.rounds_one_at_a_time());
        const std::uint64_t t0 = timed ? parallel::ticks() : 0;
        if (levels < 2 || !lasting || !waves ||
            !(team == 1 ? wave(levels) : wave_pair(levels, t))) {
          if (!waves) wave_counts_.stepped += steps / levels;
          steps_in_team(steps, error, false);
          if (error || coincident_in_team(team)) return;  // (thrown by run)
        }
        if (timed) trial_.note(waves, parallel::ticks() - t0, steps, levels);
        done += steps;
      }
    } catch (...) {
      error = std::current_exception();
    }
  }
  // One round of `levels` steps as waves on one thread; false if it was undone (the state
  // as before it).
  bool wave(std::size_t levels) {
    save_round();
    if (!sweep_up(levels, p_.size(), pairs_.size(), nullptr)) return undo_round();
    finish_round(levels, 1);
    return true;
  }
  // The same round on a team of two (every thread calls it, and gets the same answer). In
  // the folded spatial order the discs form a line with open ends (no entry spans the
  // arrays), so two blocks of discs meet at one place: thread 0 sweeps discs [0, D) upwards
  // and evaluates entries [0, E) (sweep_up), thread 1 sweeps [D, n) downwards and evaluates
  // [E, m) (sweep_down), and each level of both reaches the middle at about the same time.
  // There alone they wait for each other (WaveExchange): thread 0's entries that name thread
  // 1's discs, for thread 1 to have predicted its whole block at that level; thread 1's discs
  // that thread 0's entries name, for thread 0's kernel to have passed them all. Each disc and
  // entry goes through what it does on one thread, so the trajectory is the same bit for bit.
  // E is a chunk's start (every chunk evaluated whole by one thread: its lanes, its virial),
  // the first at or after thread 1's first entry as i, so thread 0 may evaluate a few of
  // thread 1's discs' entries; D is a multiple of 8 (no cache line written by both).
  bool wave_pair(std::size_t levels, std::size_t t) {
    WaveExchange& x = exchange_;
    team_barrier_.wait([&] {  // (the team's previous step has finished: its sums are read)
      begin_round();
      x.reserve(levels);
      const std::size_t n = p_.size(), m = pairs_.size();
      x.disc = n / 2 / disc_align * disc_align;
      x.entry =
          std::min(m, (gather_.first_i[x.disc] + virial_chunk - 1) / virial_chunk * virial_chunk);
      for (std::size_t u = 0; u < levels; ++u) {
        x.down_predicted[u].value.store(n, std::memory_order_relaxed);
        x.up_evaluated[u].value.store(0, std::memory_order_relaxed);
      }
      x.undo.store(false, std::memory_order_relaxed);
    });
    // (each thread saves its own part: what it alone writes in the round)
    if (t == 0)
      save_round_part({0, x.disc}, {0, x.entry});
    else
      save_round_part({x.disc, p_.size()}, {x.entry, pairs_.size()});
    const bool done =
        t == 0 ? sweep_up(levels, x.disc, x.entry, &x) : sweep_down(levels, x.disc, x.entry, x);
    if (!done) x.undo.store(true, std::memory_order_relaxed);  // (the other stops too)
    team_barrier_.wait([&] {
      if (x.undo.load(std::memory_order_relaxed))
        undo_round();
      else
        finish_round(levels, 2);
    });
    return !x.undo.load(std::memory_order_relaxed);
  }
  // After a round's levels: the last level's sums (each thread's deepest contact, in list
  // order of their entries), the time and the steps.
  void finish_round(std::size_t levels, std::size_t team) {
    ++wave_counts_.rounds;
    sums_[0] = ContactSums{waves_[levels - 1].run.deepest};
    if (team > 1) sums_[1] = ContactSums{down_waves_[levels - 1].run.deepest};
    finish_forces(team);
    for (std::size_t u = 0; u < levels; ++u) {
      time_ += dt_;  // (as the steps one by one add it)
      ++steps_;
    }
  }
  // The levels of a round sweeping discs [0, D) upwards and evaluating entries [0, E): one
  // thread's whole round (D = n, E = m, no exchange), or thread 0's part of a team's
  // (wave_pair). False where a block's rebuild test says yes or a pair has no normal (or, in
  // a team, where the other thread said so): the round is then undone.
  bool sweep_up(std::size_t levels, std::size_t D, std::size_t E, WaveExchange* x) {
    const std::size_t n = p_.size();
    const Mat2 h = cell_.h(), h_inv = cell_.h_inv();
    const RecordPack pack = record_pack();
    const auto gather = force_gather();
    const std::uint32_t* const reach = gather_.chunk_reach.data();
    const std::size_t chunks = (E + virial_chunk - 1) / virial_chunk;
    waves_.clear();  // (no allocation after the first round)
    for (std::size_t u = 0; u < levels; ++u)
      waves_.push_back(Wave{kernel_run(0, E, dt_, h, cell_.velocity_gradient())});
    unsigned idle = 0;
    while (waves_[levels - 1].corrected < D) {
      if (x && x->undo.load(std::memory_order_relaxed)) return false;
      bool moved = false;
      for (std::size_t u = 0; u < levels; ++u) {
        Wave& w = waves_[u];
        // (a level after the first is predicted by the pass that corrects the level before,
        // where the stepper fuses the two: fused_steps)
        if (u == 0 || !fused_steps) {
          const std::size_t ready = u == 0 ? D : waves_[u - 1].corrected;
          if (const std::size_t to = std::min(ready, w.predicted + wave_block); to > w.predicted) {
            const DiscRange block{w.predicted, to};
            Step::predict(p_, step_data_, dt_, h_inv, pack, block);
            w.predicted = to;
            moved = true;
            if (search_.block_past_limit(p_.s, h, block.begin, block.end)) return false;
          }
        }
        // (the discs this level's entries may read: its own predicted ones, and in a team the
        // other thread's block once that is predicted whole at this level)
        const std::size_t seen =
            x && w.predicted == D && x->down_predicted[u].value.load(std::memory_order_acquire) == D
                ? n
                : w.predicted;
        while (w.chunks < chunks && reach[w.chunks] <= seen) ++w.chunks;
        if (const std::size_t before = w.run.next; w.chunks * virial_chunk > before) {
          run_kernel_to<true>(w.run, w.chunks * virial_chunk);
          if (w.run.coincident) return false;
          if (x) x->up_evaluated[u].value.store(w.run.next, std::memory_order_release);
          moved = true;
        }
        // (the discs whose entries as i the kernel has passed: first_i does not decrease)
        const std::size_t d = std::size_t(std::upper_bound(gather.first_i + w.corrected + 1,
                                                           gather.first_i + w.predicted + 1,
                                                           std::uint32_t(w.run.next)) -
                                          (gather.first_i + 1));
        if (d == w.corrected) continue;
        const DiscRange block{w.corrected, d};
        w.corrected = d;
        moved = true;
        if (correct_block(levels, u, block, h_inv, gather, pack)) {
          waves_[u + 1].predicted = d;
          if (search_.block_past_limit(p_.s, h, block.begin, block.end)) return false;
        }
      }
      wait_unless(moved, idle);  // (in a team: waiting for the other thread)
    }
    return true;
  }
  // Thread 1's part of a team's round (wave_pair): its levels sweep discs [D, n) downwards,
  // block by block from the top, and evaluate entries [E, m) from the end of the list back.
  // The conditions mirror sweep_up's: a level's chunk is evaluated once its smallest disc,
  // the i of its first entry, is predicted (its j are larger); a disc is corrected once no
  // entry still to be evaluated names it, which the prefix maximum of j (chunk_reach) over
  // the chunks before tells, thread 0's among them; false as sweep_up's.
  bool sweep_down(std::size_t levels, std::size_t D, std::size_t E, WaveExchange& x) {
    const std::size_t n = p_.size(), m = pairs_.size();
    const Mat2 h = cell_.h(), h_inv = cell_.h_inv(), l = cell_.velocity_gradient();
    const RecordPack pack = record_pack();
    const auto gather = force_gather();
    const std::uint32_t* const reach = gather_.chunk_reach.data();
    const std::uint32_t* const first = pairs_.i.data();
    // (its first chunk: E is a chunk's start, or m, where thread 0 has them all)
    const std::size_t c0 = (E + virial_chunk - 1) / virial_chunk;
    // (the discs thread 0's entries name: what waits for its kernel)
    const std::size_t head = std::max<std::size_t>(D, c0 > 0 ? reach[c0 - 1] : 0);
    down_waves_.clear();
    for (std::size_t u = 0; u < levels; ++u) {
      down_waves_.push_back(Wave{kernel_run(E, m, dt_, h, l)});
      Wave& w = down_waves_.back();
      w.predicted = w.corrected = n;
      w.chunks = (m + virial_chunk - 1) / virial_chunk;
    }
    unsigned idle = 0;
    while (down_waves_[levels - 1].corrected > D) {
      if (x.undo.load(std::memory_order_relaxed)) return false;
      bool moved = false;
      for (std::size_t u = 0; u < levels; ++u) {
        Wave& w = down_waves_[u];
        if (u == 0 || !fused_steps) {
          const std::size_t ready = u == 0 ? D : down_waves_[u - 1].corrected;
          if (w.predicted > ready) {
            const std::size_t from =
                w.predicted > ready + wave_block
                    ? std::max(ready, (w.predicted - wave_block) / disc_align * disc_align)
                    : ready;
            const DiscRange block{from, w.predicted};
            Step::predict(p_, step_data_, dt_, h_inv, pack, block);
            w.predicted = from;
            x.down_predicted[u].value.store(from, std::memory_order_release);
            moved = true;
            if (search_.block_past_limit(p_.s, h, block.begin, block.end)) return false;
          }
        }
        std::size_t c = w.chunks;
        while (c > c0 && first[(c - 1) * virial_chunk] >= w.predicted) --c;
        if (c < w.chunks) {
          KernelRun r =
              kernel_run(c * virial_chunk, std::min(w.chunks * virial_chunk, m), dt_, h, l);
          run_kernel_to<true>(r, r.end);
          if (r.coincident) return false;
          // (these entries come before those evaluated so far: the first of the deepest)
          if (r.deepest.ratio >= w.run.deepest.ratio) w.run.deepest = r.deepest;
          w.chunks = c;
          moved = true;
        }
        std::size_t d = w.chunks > c0 ? std::size_t(reach[w.chunks - 1])
                        : x.up_evaluated[u].value.load(std::memory_order_acquire) == E ? D
                                                                                       : head;
        d = std::max({d, w.predicted, D});
        if (d >= w.corrected) continue;
        const DiscRange block{d, w.corrected};
        w.corrected = d;
        moved = true;
        if (correct_block(levels, u, block, h_inv, gather, pack)) {
          down_waves_[u + 1].predicted = d;
          x.down_predicted[u + 1].value.store(d, std::memory_order_release);
          if (search_.block_past_limit(p_.s, h, block.begin, block.end)) return false;
        }
      }
      wait_unless(moved, idle);
    }
    return true;
  }
  // A sweep's wait for the other thread, after a turn over its levels that moved nothing:
  // a spin, and after about 1024 of them (some 25 us) a yield to the scheduler, so that a
  // team on fewer free CPUs than threads does not crawl.
  static void wait_unless(bool moved, unsigned& idle) {
    if (moved) {
      idle = 0;
    } else if (++idle < 1024) {
      parallel::pause();
    } else {
      std::this_thread::yield();
    }
  }
  // A level's correct of a block of discs whose entries are all evaluated: their force sums
  // first, then the stepper's pass, with the next level's predict where the stepper fuses
  // the two (true: the block is then predicted at level u + 1).
  bool correct_block(std::size_t levels, std::size_t u, DiscRange block, const Mat2& h_inv,
                     const auto& gather, const auto& pack) {
    // (Every level's force sums from this one loop, ahead of its stepper's pass: the exits
    // of a disc's loops over its entries, which its entry counts set, are then predicted from
    // the levels before, which passed the same discs a little earlier. Inlined in the
    // steppers' passes, the last level's sums were a loop of their own, as dear as the first
    // level's and 2-3x the others' (instrumented): 1.05-1.12x.)
    for (std::size_t i = block.begin; i < block.end; ++i) gather(i);
    if constexpr (fused_steps)
      if (u + 1 < levels) {  // (this level's correct with the next one's predict)
        Step::correct_predict(p_, step_data_, dt_, h_inv, NoDiscHook{}, NoDiscHook{}, pack, block);
        return true;
      }
    Step::correct(p_, step_data_, dt_, h_inv, NoDiscHook{}, block);
    return false;
  }
  // The state a round changes, saved at its start: what the steps read of the step before.
  struct RoundStart {
    std::vector<Vec2> s, v, f;
    std::vector<double> omega, torque;
    typename Step::template Data<rotating> stepper;
    HistoryStore history;
  };
  void save_round() {
    begin_round();
    save_round_part({0, p_.size()}, {0, pairs_.size()});
  }
  // The discs' values of [discs) and the entries' histories of [entries): what a thread of a
  // team saves of its own part of a round, which no other thread writes (wave_pair; the
  // saved arrays sized first, and the stepper's data saved whole, by one thread).
  void save_round_part(DiscRange discs, DiscRange entries) {
    const auto part = [](const auto& from, auto& to, DiscRange r) {
      std::copy(from.begin() + std::ptrdiff_t(r.begin), from.begin() + std::ptrdiff_t(r.end),
                to.begin() + std::ptrdiff_t(r.begin));
    };
    part(p_.s, round_.s, discs);
    part(p_.v, round_.v, discs);
    part(p_.f, round_.f, discs);
    if constexpr (rotating) {
      part(p_.angular.omega, round_.omega, discs);
      part(p_.angular.torque, round_.torque, discs);
    }
    if constexpr (stores_history) part(history_, round_.history, entries);
  }
  // Sizes the saved arrays and saves the stepper's data (one thread, before a team saves its
  // parts).
  void begin_round() {
    round_.stepper = step_data_;
    round_.s.resize(p_.size());
    round_.v.resize(p_.size());
    round_.f.resize(p_.size());
    if constexpr (rotating) {
      round_.omega.resize(p_.size());
      round_.torque.resize(p_.size());
    }
    if constexpr (stores_history) round_.history.resize(pairs_.size());
  }
  bool undo_round() {
    ++wave_counts_.undone;
    p_.s = round_.s;
    p_.v = round_.v;
    p_.f = round_.f;
    if constexpr (rotating) {
      p_.angular.omega = round_.omega;
      p_.angular.torque = round_.torque;
    }
    step_data_ = round_.stepper;
    if constexpr (stores_history) history_ = round_.history;
    return false;
  }
  // The automatic choice of steps in flight (set_wavefront): from wave_min discs on, as
  // many as keep about wave_in_flight discs in a round, 2 to wave_max_levels. Measured on the
  // A-0 packing tiled (frictional Verlet, native build, one CPU of this project's VM: 1 MB
  // L2; docs/performance.md, "Steps in flight"): waves paid from 45369 discs on, not at
  // 20164; the fastest rounds held about 1.6-3.2·10⁴ discs (12 steps at N = 45369 to
  // 181476, 6 at 5·10⁵ and 10⁶), and 4·10⁴ or more were slower. Since a level's correct and
  // the next one's predict became one pass (2026-12-21), rounds of 3.1-3.6·10⁴ discs were the
  // fastest at 5·10⁵ and 10⁶ (9-10 and 6 steps: 1.02-1.06x the 7 and 4 that 2.4·10⁴ gave,
  // Gear too; 12 steps at 5·10⁵ and 8 at 10⁶ no better). With blocks of 1024 discs (was 256)
  // a level trails the one before by about 770 discs more, so rounds of 42000 keep those
  // steps; 36000 chose 8 and 5 there, slower than 10 and 6 with the same blocks. Since the
  // rows became 0.6 of a diameter (the widest entry 3799 at 10^6), 42000 chose 8 steps at
  // 10^6, and 10 ran 1.025x (Verlet) and 1.027x (Gear) faster, 12 no faster than 10; at
  // 5·10^5, 12 against 11: 1.001 (2026-12-21, late). Hence 50000: 10 and 12 steps there,
  // with at most 12. With the force sums' fixed slots (2026-12-24, night), more steps paid
  // wherever that cap had bound, one thread, same binary, CPU 1, 3-4 runs each, medians of
  // segments, speed against the 12 (10 at 10^6) that 50000 gave: 3 x 3 27 steps 1.03, 40
  // 1.036; 4 x 4 23 1.030, 32 1.057; 6 x 6 18 1.051, 24 1.056, 32 1.048 (Gear 24 1.098,
  // frictionless 1.032); 10 x 10 13 1.001, 17 1.020, 18 1.019, 24 0.964; 14 x 14 13 1.044 and
  // 1.080, 16 1.027; the strip 1 x 36 24 1.068, 38 1.102 (docs/performance.md, "More steps in
  // flight"). Hence 65000 and at most 40.
  static constexpr std::size_t wave_in_flight = 65000;
  static constexpr std::size_t wave_max_levels = 40;
  // A team of two's steps in flight, as one thread's before (each thread's round beside the
  // other's, in the one L3): with 13 at 10^6 (65000) two threads ran 0.86-0.87x the 10 that
  // 50000 gives (median segments, 3 and 5 alternations, noisy), though at 6 x 6 24 ran 1.097x
  // the 12: not yet measured enough to move.
  static constexpr std::size_t team_wave_in_flight = 50000, team_wave_max_levels = 12;
  // A team of two runs waves from this many discs on (wave_pair). Its two threads, each
  // against the faster CPU's one thread with its default (waves), A-0 tiled, median segments,
  // 3 rounds (2026-12-21, late): step by step 2.00 and waves 1.85 at N = 80656, 1.84 and 1.88
  // at 181476, 1.23 and 1.88 at 504100, 1.18 and 1.86 at 988036; at N = 5041 waves lost
  // (1.42 against 1.62 with 8 steps in flight).
  static constexpr std::size_t team_wave_min = 4 * large_sample;
  // Rounds run only while the list's life (the steps between its two latest builds, or the
  // present list's age if longer) is at least this many rounds long; otherwise the steps run
  // one by one (a granular gas).
  static constexpr std::size_t wave_patience = 8;
  // The automatic choice's trial (one thread, wave_trial_min to wave_min discs): a round as
  // waves and wave_trial_burst rounds' steps one at a time, in turn, each timed in ticks per
  // step, until each way has wave_trial_rounds; the faster by its median (a run that the
  // machine stalled moves a median less than a sum) is then taken for wave_trial_life rounds'
  // steps, and the trial starts again (the machine's phase and the list move). Either way the
  // trajectory is the same bit for bit: only the speed depends on the timing.
  static constexpr std::size_t wave_trial_life = 400;
  struct WaveTrial {
    std::array<std::array<double, wave_trial_rounds>, 2> per_step{};  // [waves, one at a time]
    std::array<std::size_t, 2> count{};
    int choice = -1;        // -1 trying; 0 waves; 1 one at a time
    std::size_t since = 0;  // rounds' steps since the choice
    bool waves_next() const { return choice >= 0 ? choice == 0 : count[0] <= count[1]; }
    // (how many rounds' steps the next run one at a time takes)
    std::size_t rounds_one_at_a_time() const {
      return choice < 0 ? wave_trial_burst : wave_trial_life - since;
    }
    // A timed run of `steps` steps (`waves`: one round; otherwise one at a time), rounds of
    // `levels` steps.
    void note(bool waves, std::uint64_t ticks, std::size_t steps, std::size_t levels) {
      if (choice >= 0) {
        if ((since += steps / levels) >= wave_trial_life) *this = WaveTrial{};
        return;
      }
      if (!waves && steps < wave_trial_burst * levels) return;  // (cut short by the run's end)
      const int way = waves ? 0 : 1;
      per_step[way][count[way]++] = double(ticks) / double(steps);
      if (count[0] == wave_trial_rounds && count[1] == wave_trial_rounds)
        choice = median(per_step[0]) <= median(per_step[1]) ? 0 : 1;
    }
    static double median(std::array<double, wave_trial_rounds> x) {
      std::sort(x.begin(), x.end());
      return 0.5 * (x[(wave_trial_rounds - 1) / 2] + x[wave_trial_rounds / 2]);
    }
  };

  // One set of sums per thread (the virial, the deepest contact, a coincident pair); each
  // kernel call resets its own.
  void prepare_team() {
    if (sums_.size() < std::size_t(threads_)) sums_.resize(std::size_t(threads_));
    if constexpr (Cell::deforming) kinetic_.resize(KineticStress::chunks(p_.size()));
    if (disc_split_.team() != std::size_t(threads_)) {
      disc_split_.reset(std::size_t(threads_));
      entry_split_.reset(std::size_t(threads_));
    }
    if constexpr (requires { search_.prepare_team(threads_); }) search_.prepare_team(threads_);
  }
  // What is derived from the pair list (built with the list; after a checkpoint is loaded,
  // here): the index that gathers the pair forces onto the discs, the chunks' virial slots,
  // and each entry's image shift as one byte (what the kernel reads in place of the shift's
  // 16: a list entry is read every step). The list's order is checked first: the gather's
  // ranges as i, the kernel's windows of discs i and the history's carry-over rely on it.
  void prepare_gather() {
    if (gather_.valid) return;
    require_sorted(pairs_, p_.size());
    gather_.build(pairs_, p_.size(), virial_chunk);
    // (the zero entry after the list's, ForceGather's empty slots: never written; reserved
    // first, so that the push does not double the capacity)
    pair_force_.reserve(pairs_.size() + 1);
    pair_force_.resize(pairs_.size());
    pair_force_.push_back(Vec2::Zero());
    if constexpr (rotating) pair_ft_.assign(pairs_.size() + 1, 0.0);
    if constexpr (sums_virial)
      chunk_virial_.resize((pairs_.size() + virial_chunk - 1) / virial_chunk);
    pair_image_.resize(pairs_.size());
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      const Vec2& sh = pairs_.shift[k];
      if (!unit_image(sh))
        throw std::logic_error("simulation: the search gave pair " + std::to_string(k) +
                               " an image shift outside {-1, 0, 1} (positions are wrapped)");
      pair_image_[k] = std::uint8_t(int(sh.x() + 1.0) | int(sh.y() + 1.0) << 2);
    }
  }
  // Entry k of a half list of n discs as it must be (gdem::NeighbourSearch): i < j < n, and
  // after entry k - 1 in the order of i, then j.
  static bool in_half_list_order(const PairList& list, std::size_t k, std::size_t n) {
    const auto i = list.i[k], j = list.j[k];
    return i < j && j < n &&
           (k == 0 || list.i[k - 1] < i || (list.i[k - 1] == i && list.j[k - 1] < j));
  }
  static void require_sorted(const PairList& list, std::size_t n) {
    for (std::size_t k = 0; k < list.size(); ++k)
      if (!in_half_list_order(list, k, n))
        throw std::logic_error("simulation: the search's pair " + std::to_string(k) + " (" +
                               std::to_string(list.i[k]) + ", " + std::to_string(list.j[k]) +
                               ") breaks the half list's order (i < j < " + std::to_string(n) +
                               ", sorted by i then j)");
  }
  // Whether both components of an image shift are -1, 0 or 1: the searches see wrapped
  // positions, |s_j - s_i| < 1, so the nearest image is at most one cell away.
  static bool unit_image(const Vec2& sh) {
    const auto unit = [](double x) { return x == -1.0 || x == 0.0 || x == 1.0; };
    return unit(sh.x()) && unit(sh.y());
  }

  // A force evaluation by every thread of a team (or by the one thread alone). Thread t
  // evaluates its block of the pair list (entry_split_), storing each pair's force (and
  // tangential force) with its entry and summing the virial; after a barrier each thread
  // gathers, for its own static block of discs, the forces of the entries that name the disc
  // (as i, then as j, in list order). The discs' forces are thus the same sums in the same
  // order for any thread count and any split, and no thread writes what another reads in the
  // same phase (no per-thread force buffers to clear and add: with the discs in spatial
  // order, a thread's pairs and discs stay in its own cache).
  void forces_in_team(double step, const Mat2& h, const Mat2& l, bool advance) {
    const auto nt = std::size_t(parallel::team_size()), t = std::size_t(parallel::team_rank());
    if (t == 0) team_ = nt;
    pack_records();  // shared out, with a barrier: every thread then reads all records
    const std::size_t m = pairs_.size();
    contacts(entry_split_.start(t, nt, m, virial_chunk),
             entry_split_.start(t + 1, nt, m, virial_chunk), step, h, l, advance, sums_[t]);
    team_barrier_.wait();
    with_force_gather([&](const auto& gather) {
      GDEM_FOR_EACH_DISC
      for (std::size_t i = 0; i < p_.size(); ++i) gather(i);
    });
  }

  // Disc i's force (and torque) from the entries that name it, in list order: the driver's
  // hook in correct's pass. The hooks hold the arrays' data pointers, taken once per pass
  // (through the vectors they would be re-read after every store: Eigen's and the intrinsics'
  // stores may alias anything: a native step was ~12 % slower). Two forms, the same sums bit
  // for bit (fixed_slot_sums): loops over the disc's entries as i and as j, or (Slots) the
  // first gather_slots entries of each kind in that many slots, an empty slot reading the
  // zero entry, and the rest in loops. Adding that +0 leaves a sum as it was (a sum started at
  // +0 is never -0), so the slots change the loops' exits, not the arithmetic. (Two types: the
  // loops' form with a test for the slots in it ran 0.90x, frictionless at N = 5041.)
  template <bool Slots>
  struct ForceGather {
    const Vec2* pair_force;
    const double* pair_ft;  // rotating scenes only
    const std::uint32_t *first_i, *first_j, *by_j;
    const std::uint32_t* slot_j;  // (PairGather::slot_j: Slots only)
    std::uint32_t zero;           // (the zero entry, after the list's: pair_force[zero] = 0)
    Vec2* f;
    double* torque;  // rotating scenes only
    const double* radius;
    void operator()(std::size_t i) const {
      Vec2 sum = Vec2::Zero();
      [[maybe_unused]] double ft = 0.0;
      const auto as_i = [&](std::uint32_t k) {
        sum += pair_force[k];
        if constexpr (rotating) ft += pair_ft[k];
      };
      const auto as_j = [&](std::uint32_t k) {
        sum -= pair_force[k];
        if constexpr (rotating) ft += pair_ft[k];
      };
      std::uint32_t k = first_i[i], e = first_j[i];
      const std::uint32_t k_end = first_i[i + 1], e_end = first_j[i + 1];
      if constexpr (Slots) {
        for (std::uint32_t u = 0; u < gather_slots; ++u) as_i(k + u < k_end ? k + u : zero);
        k += gather_slots;
      }
      for (; k < k_end; ++k) as_i(k);
      if constexpr (Slots) {
        for (std::uint32_t u = 0; u < gather_slots; ++u) as_j(slot_j[i * gather_slots + u]);
        e += gather_slots;
      }
      for (; e < e_end; ++e) as_j(by_j[e]);
      f[i] = sum;
      if constexpr (rotating) torque[i] = radius[i] * ft;
    }
  };
  // (valid until the list is rebuilt; Slots only where fixed_slot_sums)
  template <bool Slots = false>
  ForceGather<Slots> force_gather() {
    ForceGather<Slots> g{pair_force_.data(),
                         nullptr,
                         gather_.first_i.data(),
                         gather_.first_j.data(),
                         gather_.by_j.data(),
                         gather_.slot_j.data(),
                         std::uint32_t(pairs_.size()),
                         p_.f.data(),
                         nullptr,
                         p_.radius.data()};
    if constexpr (rotating) {
      g.pair_ft = pair_ft_.data();
      g.torque = p_.angular.torque.data();
    }
    return g;
  }
  // f(the gather of a step one at a time): in fixed slots where fixed_slot_sums. (Inlined, the
  // step loop's lambda too: called as functions, the loops' form ran 0.97x at N = 5041.)
  template <class F>
  [[gnu::always_inline]] void with_force_gather(F&& f) {
    if (fixed_slot_sums())
      f(force_gather<true>());
    else
      f(force_gather<false>());
  }

  // Which list entries name each disc: as i, entries [first_i[d], first_i[d + 1]) (the list
  // is sorted by i); as j, entries by_j[first_j[d] .. first_j[d + 1]), in list order, the
  // first gather_slots of them also in slot_j[d * gather_slots ..], the zero entry (the
  // list's size) in the slots left over (built from fixed_slots_min discs on: ForceGather).
  struct PairGather {
    std::vector<std::uint32_t> first_i, first_j, by_j, next;  // (next: build's cursor)
    std::vector<std::uint32_t> slot_j;
    // per chunk of `chunk` entries: 1 + the largest j of the entries up to its end (the discs
    // a wave must have predicted before it evaluates the chunk)
    std::vector<std::uint32_t> chunk_reach;
    std::uint32_t widest = 0;  ///< the largest j - i of an entry (the discs it spans)
    bool valid = false;        ///< false after every change of the list
    void build(const PairList& list, std::size_t n, std::size_t chunk) {
      // (entries and the zero entry after them are numbered in 32 bits, with room for a
      // disc's slots past its last entry)
      if (list.size() >= std::size_t(std::numeric_limits<std::uint32_t>::max()) - gather_slots)
        throw std::length_error("simulation: the pair list has too many entries for 32 bits");
      chunk_reach.assign((list.size() + chunk - 1) / chunk, 0);
      std::uint32_t reach = 0;
      widest = 0;
      for (std::size_t k = 0; k < list.size(); ++k) {
        reach = std::max(reach, list.j[k] + 1);
        chunk_reach[k / chunk] = reach;
        widest = std::max(widest, list.j[k] - list.i[k]);
      }
      first_i.assign(n + 1, 0);
      first_j.assign(n + 1, 0);
      for (std::size_t k = 0; k < list.size(); ++k) {
        ++first_i[list.i[k] + 1];
        ++first_j[list.j[k] + 1];
      }
      for (std::size_t d = 0; d < n; ++d) {
        first_i[d + 1] += first_i[d];
        first_j[d + 1] += first_j[d];
      }
      by_j.resize(list.size());
      next.assign(first_j.begin(), first_j.end() - 1);
      for (std::size_t k = 0; k < list.size(); ++k) by_j[next[list.j[k]]++] = std::uint32_t(k);
      slot_j.clear();
      if (n >= fixed_slots_min) {
        slot_j.assign(n * gather_slots, std::uint32_t(list.size()));
        for (std::size_t d = 0; d < n; ++d)
          for (std::uint32_t u = 0; u < gather_slots && first_j[d] + u < first_j[d + 1]; ++u)
            slot_j[d * gather_slots + u] = by_j[first_j[d] + u];
      }
      valid = true;
    }
  };

  // Whether a thread of the team met a pair with no normal (read by all after the contacts'
  // barrier: every thread gets the same answer).
  bool coincident_in_team(std::size_t team) const {
    for (std::size_t u = 0; u < team; ++u)
      if (sums_[u].coincident) return true;
    return false;
  }

  // After a team's contacts: the virial, the sum of the chunks' in list order (whatever the
  // team), and the deepest contact, the first in list order of the deepest.
  void finish_forces(std::size_t team) {
    DeepestContact deepest;
    for (std::size_t u = 0; u < team; ++u) {
      const ContactSums& a = sums_[u];
      if (a.coincident) throw_coincident(a.ci, a.cj);
      if (a.deepest.ratio > deepest.ratio) deepest = a.deepest;
    }
    if constexpr (sums_virial) {
      double xx = 0.0, xy = 0.0, yx = 0.0, yy = 0.0;
      for (const auto& c : chunk_virial_) {
        xx += c[0];
        xy += c[1];
        yx += c[2];
        yy += c[3];
      }
      contact_virial_ << xx, xy, yx, yy;
    }
    deepest_ = deepest;
  }

  // What one kernel call finds besides the pairs' forces and the chunks' virials: the deepest
  // contact, and a coincident pair if one was met (thrown after the loop, outside threads).
  struct ContactSums {
    DeepestContact deepest{};
    bool coincident = false;
    std::size_t ci = 0, cj = 0;
  };

  // The contacts of pairs [k0, k1) of the list, each pair's force (and tangential force)
  // stored with its entry, the rest summed into `acc`: the advancing kernel (the springs take
  // the step's slip and separated pairs lose their history) or the re-evaluating one (history
  // read, never written).
  void contacts(std::size_t k0, std::size_t k1, double step, const Mat2& h, const Mat2& l,
                bool advance, ContactSums& acc) {
    if (advance)
      contact_kernel<true>(k0, k1, step, h, l, acc);
    else
      contact_kernel<false>(k0, k1, step, h, l, acc);
  }

  // The contact kernel. Entries go through the law in groups of simd::width (one contact
  // per lane of a vector, T = simd::Doubles) when the law is written for both lane types
  // (VectorisedLaw), one at a time otherwise and for the tail of the list (T = double): one
  // body, `evaluate_lanes`, for both. Every lane of a vector is computed: a lane whose discs
  // do not touch gets harmless kinematics and its result is discarded by selects, so no branch
  // depends on the data (one contact at a time, a pair apart ends early instead). Per group,
  // the discs' state is gathered (or, with AVX-512, transposed from records), the pairs'
  // forces are stored with their entries, and in a deforming cell the virial is summed per
  // lane (added in lane order at the end: the same sums in the same order every run). Nothing is
  // written to the discs: forces_in_team gathers each disc's entries afterwards (a scatter from the
  // lanes, where the same disc occurs in several, would chain loads and stores to one address).
  static constexpr bool vectorised = VectorisedLaw<Law>;
  using Lanes = std::conditional_t<vectorised, simd::Doubles, double>;
  static constexpr std::size_t lanes = vectorised ? simd::width : 1;

  // With AVX-512 each disc's kinematics are also kept as one 64-byte record (s, v, R, w, dr),
  // written once per force evaluation: a lane group then loads 8 records whole and
  // transposes them (simd::transpose8) instead of assembling 8 fields lane by lane (for its
  // j ends; its i ends, a few consecutive discs, are mostly permuted from the arrays: see
  // load_discs). A stepper that stores its increments (Gear) has nine fields: its record
  // holds dtheta in w's place, and the spins, which only the slip rate needs, are gathered
  // where the law reads it. Its increments are then in the records only (RecordPack), and
  // both ends of a lane group are transposed from records.
  static constexpr bool packed_records = vectorised && simd::transposes;
  // Whether the step's displacement dr and rotation dtheta are dt v and dt w of the velocities
  // the kernel reads (the stepper's trait, gdem::Stepper): the kernel then takes dt times the
  // relative velocity and the spins, and the stepper stores neither (nor does a record).
  static constexpr bool increments_from_velocity = IncrementsFromVelocity<Step>;
  // Whether h(1, 0) and L(1, 0) are zero at all times (gdem::UpperTriangularCell): the kernel
  // then leaves their products out of the branch vector and the affine velocity. A sheared
  // step ran 1.05-1.07x so (docs/performance.md): the kernel holds two live vectors fewer.
  static constexpr bool triangular = UpperTriangularCell<Cell>;
  static_assert(!rotating || increments_from_velocity || StoresIncrements<Step>,
                "a stepper whose increments are not dt v must store them (gdem::Stepper)");
  // Whether the records alone hold the step's increments (RecordPack, load_discs).
  static constexpr bool increments_in_records =
      packed_records && rotating && !increments_from_velocity;
  struct alignas(64) DiscRecord {
    double x[8];
  };
  // Disc i's record: the driver's hook in predict's pass (the pointers as ForceGather's). It
  // keeps the increments of a stepper that stores them (gdem::KeepsIncrements): shown them in
  // a group, the stepper writes them only here, and the kernel reads them from the records.
  struct RecordPack {
    static constexpr bool keeps_increments = increments_in_records;
    const Vec2 *s, *v;
    const double* radius;
    const double* omega;   // rotating scenes whose stepper does not store increments
    const Vec2* dr;        // rotating scenes whose stepper stores increments
    const double* dtheta;  // (the same)
    DiscRecord* records;
    // (One disc from the arrays. Where the records alone hold the increments, the stepper's
    // arrays of them are current only where the driver wrote them itself: the jerk estimate,
    // the one force evaluation outside the steps that advances the springs.)
    void operator()([[maybe_unused]] std::size_t i) const {
      if constexpr (packed_records) {
        static constexpr double none[2] = {0.0, 0.0};
        if constexpr (rotating && !increments_from_velocity)  // (dtheta in the spin's place)
          simd::store_record(s[i].data(), v[i].data(), radius[i], dtheta[i], dr[i].data(),
                             records[i].x);
        else if constexpr (rotating)
          simd::store_record(s[i].data(), v[i].data(), radius[i], omega[i], none, records[i].x);
        else
          simd::store_record(s[i].data(), v[i].data(), radius[i], 0.0, none, records[i].x);
      }
    }
    // Disc i's record again, its position wrapped by a rebuild: the step's increments, where
    // the records alone hold them, are kept from the record.
    void rewrapped(std::size_t i) const {
      if constexpr (increments_in_records) {
        double* const x = records[i].x;
        simd::store_record(s[i].data(), v[i].data(), radius[i], x[5], x + 6, x);
      } else {
        (*this)(i);
      }
    }
    // Four discs' records from the values their pass holds in registers (simd::Moved4).
    void operator()([[maybe_unused]] std::size_t i, [[maybe_unused]] const simd::Pairs4& g,
                    [[maybe_unused]] const simd::Moved4& m) const {
      if constexpr (packed_records) {
        const simd::Doubles r = g.load_singles(radius + i);
        if constexpr (rotating && !increments_from_velocity)
          g.store_records(m.s, m.v, r, m.dtheta, m.dr, records[i].x);
        else
          g.store_records(m.s, m.v, r, m.w, simd::Doubles{}, records[i].x);
      }
    }
  };
  RecordPack record_pack() {
    RecordPack r{p_.s.data(), p_.v.data(), p_.radius.data(), nullptr,
                 nullptr,     nullptr,     records_.data()};
    if constexpr (rotating && increments_from_velocity) r.omega = p_.angular.omega.data();
    if constexpr (rotating && !increments_from_velocity) {
      r.dr = step_data_.angular.dr.data();
      r.dtheta = step_data_.angular.dtheta.data();
    }
    return r;
  }
  void pack_records() {
    if constexpr (packed_records) {
      const RecordPack pack = record_pack();
      GDEM_FOR_EACH_DISC
      for (std::size_t i = 0; i < p_.size(); ++i) pack(i);
    }
  }

  // What the kernel reads: the list, the discs, the cell, the law.
  struct KernelView {
    Law law;
    double h00, h01, h10, h11, l00, l01, l10, l11, step;
    const std::uint32_t *pi, *pj;
    const std::uint8_t* image;  // each entry's shift: (x + 1) | (y + 1) << 2
    const double *s, *v, *radius, *m_ij, *sqrt_m_ij;
    const double* omega;        // rotating scenes only
    const double *dr, *dtheta;  // and a stepper that stores increments
    History* hist;              // laws with history only
    const DiscRecord* records;  // packed_records only
    bool slip_rate;             // whether the law reads kin.slip_rate
    std::size_t discs;          // how many
  };
  // One end of the pairs of a lane group: position, velocity, radius, spin, displacement,
  // rotation (the last three in rotating scenes; the increments where the stepper stores them;
  // the spin, with AVX-512 and such a stepper, only once the kernel knows it needs it).
  template <class T>
  struct DiscLanes {
    T sx, sy, vx, vy, r, w, drx, dry, dtheta;
  };
  // The discs idx[k], idx[k + 1], ... of a lane group. Sorted: the side the list is sorted by
  // (i), whose group names a few consecutive discs: where they lie within 8, each field is
  // one permutation of 8 consecutive values (simd::Window8) instead of a record transpose,
  // unless the increments are in the records alone (Gear: both ends transposed and no stores
  // of its arrays, 1.055-1.062x its windows and arrays, 2026-12-21; Verlet's windows 1.03x).
  template <class T, bool Sorted>
  [[gnu::always_inline]] static inline DiscLanes<T> load_discs(const KernelView& w,
                                                               const std::uint32_t* idx,
                                                               std::size_t k) {
    DiscLanes<T> d{};
    if constexpr (Sorted && packed_records && simd::is_vector<T> && !increments_in_records) {
      const std::uint32_t first = idx[k];
      if (windowed_group(idx, k, w.discs)) {
        const simd::Window8 win(idx + k, first);
        win.take_xy(w.s + 2 * first, d.sx, d.sy);
        win.take_xy(w.v + 2 * first, d.vx, d.vy);
        d.r = win.take(w.radius + first);
        if constexpr (rotating && increments_from_velocity) d.w = win.take(w.omega + first);
        if constexpr (rotating && !increments_from_velocity) {
          win.take_xy(w.dr + 2 * first, d.drx, d.dry);
          d.dtheta = win.take(w.dtheta + first);
        }
        return d;
      }
    }
    if constexpr (packed_records && simd::is_vector<T>) {
      const double* rows[simd::width];
      for (std::size_t l = 0; l < simd::width; ++l) rows[l] = w.records[idx[k + l]].x;
      T c[8];
      simd::transpose8(rows, c);
      if constexpr (rotating && !increments_from_velocity)  // (dtheta in w's place)
        d = {c[0], c[1], c[2], c[3], c[4], T{}, c[6], c[7], c[5]};
      else
        d = {c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], T{}};
    } else {
      d.sx = gather<T>(w.s, idx, k, 2, 0);
      d.sy = gather<T>(w.s, idx, k, 2, 1);
      d.vx = gather<T>(w.v, idx, k, 2, 0);
      d.vy = gather<T>(w.v, idx, k, 2, 1);
      d.r = gather<T>(w.radius, idx, k, 1, 0);
      if constexpr (rotating) {
        d.w = gather<T>(w.omega, idx, k, 1, 0);
        if constexpr (increments_in_records) {  // (one disc: the tail of the list)
          const double* const x = w.records[idx[k]].x;
          d.dtheta = x[5];
          d.drx = x[6];
          d.dry = x[7];
        } else if constexpr (!increments_from_velocity) {
          d.drx = gather<T>(w.dr, idx, k, 2, 0);
          d.dry = gather<T>(w.dr, idx, k, 2, 1);
          d.dtheta = gather<T>(w.dtheta, idx, k, 1, 0);
        }
      }
    }
    return d;
  }
  // What a group of lanes gives back: the force on i and the branch vector, the tangential
  // force (the torques are R_i ft and R_j ft), the overlap (0 unless touching) and the
  // smaller radius, and 1 for a pair at zero distance or not finite (no normal exists).
  template <class T>
  struct LaneOut {
    T fx, fy, rx, ry, ft, overlap, smaller_radius, undefined;
  };

  // Disc data of lanes k, k+1, ...: base[idx[k + l] * stride + c].
  template <class T>
  [[gnu::always_inline]] static inline T gather(const double* base, const std::uint32_t* idx,
                                                std::size_t k, std::size_t stride, std::size_t c) {
    if constexpr (simd::is_vector<T> && simd::transposes) {
      return simd::gather8(base, idx + k, stride, c);
    } else if constexpr (simd::is_vector<T>) {
      T x{};
      for (std::size_t l = 0; l < simd::width; ++l)
        x[l] = base[std::size_t(idx[k + l]) * stride + c];
      return x;
    } else {
      return base[std::size_t(idx[k]) * stride + c];
    }
  }
  // Entry data of lanes k, k+1, ...: base[(k + l) * stride + c].
  template <class T>
  [[gnu::always_inline]] static inline T entries(const double* base, std::size_t k,
                                                 std::size_t stride, std::size_t c) {
    if constexpr (simd::is_vector<T>) {
      T x{};
      for (std::size_t l = 0; l < simd::width; ++l) x[l] = base[(k + l) * stride + c];
      return x;
    } else {
      return base[k * stride + c];
    }
  }

  // The history of lanes k, k+1, ... as the law's HistoryOf<T> (a History is made of
  // doubles: double c of lane l goes to lane l of member c), and back, where separated
  // lanes get a fresh History. A history of one double (the Coulomb spring's) is one vector
  // load and one blended store (copied lane by lane it cost the frictional step ~4 %).
  static constexpr std::size_t history_doubles =
      stores_history ? sizeof(History) / sizeof(double) : 0;
  template <class T>
  using HistoryLanes = HistoryOfT<Law, T>;
  template <class T>
  static HistoryLanes<T> load_history([[maybe_unused]] const History* h,
                                      [[maybe_unused]] std::size_t k) {
    if constexpr (!stores_history) {
      return {};
    } else if constexpr (!simd::is_vector<T>) {
      return h[k];
    } else if constexpr (history_doubles == 1) {
      T a;
      __builtin_memcpy(&a, static_cast<const void*>(h + k), sizeof(T));
      return std::bit_cast<HistoryLanes<T>>(a);
    } else {
      std::array<T, history_doubles> a;
      for (std::size_t l = 0; l < simd::width; ++l) {
        const auto x = std::bit_cast<std::array<double, history_doubles>>(h[k + l]);
        for (std::size_t c = 0; c < history_doubles; ++c) a[c][l] = x[c];
      }
      return std::bit_cast<HistoryLanes<T>>(a);
    }
  }
  template <class T, class M>
  static void store_history(History* h, std::size_t k, const M& live, const HistoryLanes<T>& x) {
    if constexpr (!simd::is_vector<T>) {
      h[k] = live ? x : History{};
    } else if constexpr (history_doubles == 1) {
      const T a = std::bit_cast<T>(x);
      const T fresh = simd::broadcast<T>(std::bit_cast<double>(History{}));
      const T y = simd::select(live, a, fresh);
      __builtin_memcpy(static_cast<void*>(h + k), &y, sizeof(T));  // (History: trivially copyable)
    } else {
      const auto a = std::bit_cast<std::array<T, history_doubles>>(x);
      const auto fresh = std::bit_cast<std::array<double, history_doubles>>(History{});
      for (std::size_t l = 0; l < simd::width; ++l) {
        std::array<double, history_doubles> y;
        for (std::size_t c = 0; c < history_doubles; ++c) y[c] = live[l] ? a[c][l] : fresh[c];
        h[k + l] = std::bit_cast<History>(y);
      }
    }
  }

  // An image shift's component from its two bits of the entry's code (a load: cheaper than a
  // conversion from integer in the lane-by-lane path).
  static constexpr double unit_offset[4] = {-1.0, 0.0, 1.0, 0.0};

  // Entries k, k+1, ... (one per lane of T).
  template <class T, bool Advance>
  [[gnu::always_inline]] static inline LaneOut<T> evaluate_lanes(const KernelView& w,
                                                                 std::size_t k) {
    using simd::select;
    const T zero{}, one = simd::broadcast<T>(1.0);
    DiscLanes<T> a = load_discs<T, true>(w, w.pi, k), b = load_discs<T, false>(w, w.pj, k);
    T shift_x, shift_y;
    if constexpr (simd::is_vector<T> && simd::transposes) {
      simd::image_shift8(w.image + k, shift_x, shift_y);
    } else if constexpr (simd::is_vector<T>) {
      for (std::size_t l = 0; l < simd::width; ++l) {
        shift_x[l] = unit_offset[w.image[k + l] & 3];
        shift_y[l] = unit_offset[w.image[k + l] >> 2];
      }
    } else {
      shift_x = unit_offset[w.image[k] & 3];
      shift_y = unit_offset[w.image[k] >> 2];
    }
    const T dsx = b.sx - a.sx + shift_x, dsy = b.sy - a.sy + shift_y;
    const T rx = w.h00 * dsx + w.h01 * dsy,
            ry = triangular ? w.h11 * dsy : w.h10 * dsx + w.h11 * dsy;
    const T d2 = rx * rx + ry * ry;
    const T ri = a.r, rj = b.r;
    const T reach = ri + rj, reach2 = reach * reach;
    if constexpr (!simd::is_vector<T>) {
      if (!(d2 < reach2)) {  // one contact at a time: a pair apart (or not finite) ends here
        if constexpr (stores_history && Advance) w.hist[k] = History{};
        LaneOut<T> o{};
        o.undefined = d2 >= reach2 ? 0.0 : 1.0;
        return o;
      }
    }
    const auto live = simd::both(d2<reach2, d2> zero);
    const T inv_d = simd::rsqrt(select(live, d2, reach2));
    const T d = select(live, d2, reach2) * inv_d;
    const T nx = rx * inv_d, ny = ry * inv_d;
    T vrx = b.vx - a.vx, vry = b.vy - a.vy;
    if constexpr (Cell::deforming) {
      vrx += w.l00 * rx + w.l01 * ry;
      vry += triangular ? w.l11 * ry : w.l10 * rx + w.l11 * ry;
    }
    ContactKinematicsOf<T> kin{reach - d, -(vrx * nx + vry * ny), zero,
                               entries<T>(w.m_ij, k, 1, 0)};
    kin.sqrt_reduced_mass = entries<T>(w.sqrt_m_ij, k, 1, 0);
    [[maybe_unused]] const T tx = -ny, ty = nx;
    if constexpr (rotating) {
      if constexpr (packed_records && simd::is_vector<T> && !increments_from_velocity) {
        if (w.slip_rate) {  // (the spins are not in such a record)
          a.w = gather<T>(w.omega, w.pi, k, 1, 0);
          b.w = gather<T>(w.omega, w.pj, k, 1, 0);
          kin.slip_rate = vrx * tx + vry * ty - (ri * a.w + rj * b.w);
        }
      } else {
        kin.slip_rate = vrx * tx + vry * ty - (ri * a.w + rj * b.w);
      }
      if constexpr (Advance) {
        // Relative displacement over the step, projected on t at mid-step (midpoint rule
        // for the turning contact frame).
        T dux, duy;
        if constexpr (increments_from_velocity) {  // dr = dt v: dt times the relative velocity
          dux = w.step * vrx;
          duy = w.step * vry;
        } else {
          dux = b.drx - a.drx;
          duy = b.dry - a.dry;
          if constexpr (Cell::deforming) {
            dux += w.step * (w.l00 * rx + w.l01 * ry);
            duy += w.step * (triangular ? w.l11 * ry : w.l10 * rx + w.l11 * ry);
          }
        }
        const T mx = rx - 0.5 * dux, my = ry - 0.5 * duy;
        const T mid2 = mx * mx + my * my;
        const T inv_mid = simd::rsqrt(select(mid2 > zero, mid2, reach2));
        T dtheta_i, dtheta_j;
        if constexpr (increments_from_velocity) {  // the same product the stepper stored
          dtheta_i = w.step * a.w;
          dtheta_j = w.step * b.w;
        } else {
          dtheta_i = a.dtheta;
          dtheta_j = b.dtheta;
        }
        kin.slip = (duy * mx - dux * my) * inv_mid - (ri * dtheta_i + rj * dtheta_j);
      }
    }
    HistoryLanes<T> hk = load_history<T>(w.hist, k);
    const ContactForceOf<T> c = w.law.evaluate(kin, hk);
    if constexpr (stores_history && Advance) store_history<T>(w.hist, k, live, hk);
    const T fn = select(live, c.fn, zero);
    LaneOut<T> o{-fn * nx, -fn * ny, rx, ry, zero, zero, zero, zero};
    if constexpr (rotating) {
      const T ft = select(live, c.ft, zero);
      o.fx += ft * tx;
      o.fy += ft * ty;
      o.ft = ft;
    }
    o.overlap = select(live, reach - d, zero);
    o.smaller_radius = simd::min(ri, rj);
    o.undefined = select(d2 >= reach2, zero, select(d2 > zero, zero, one));
    return o;
  }

  // Sums of one kernel call: the virial per lane, the deepest contact, a pair with no normal.
  template <class T>
  struct KernelSums {
    T vxx{}, vxy{}, vyx{}, vyy{}, undefined{};
  };

  // Entries k, k+1, ...: evaluated, their forces (interleaved x, y) and tangential forces
  // stored with the entries, the virial and the deepest contact summed.
  template <class T, bool Advance>
  [[gnu::always_inline]] static inline void take_lanes(const KernelView& w, std::size_t k,
                                                       double* pf, [[maybe_unused]] double* pft,
                                                       KernelSums<T>& sums,
                                                       DeepestContact& deepest) {
    constexpr std::size_t n = simd::is_vector<T> ? simd::width : 1;
    const LaneOut<T> o = evaluate_lanes<T, Advance>(w, k);
    if constexpr (!simd::is_vector<T>) {
      if (o.smaller_radius == 0.0) {  // one contact at a time: the pair is apart, no force
        pf[2 * k] = pf[2 * k + 1] = 0.0;
        if constexpr (rotating) pft[k] = 0.0;
        sums.undefined += o.undefined;
        return;
      }
    }
    if constexpr (sums_virial) {
      sums.vxx -= o.fx * o.rx;
      sums.vxy -= o.fx * o.ry;
      sums.vyx -= o.fy * o.rx;
      sums.vyy -= o.fy * o.ry;
    }
    sums.undefined += o.undefined;
    simd::store_interleaved(o.fx, o.fy, pf + 2 * k);
    if constexpr (rotating) simd::store(o.ft, pft + k);
    // the deepest contact, overlap / smaller radius (divided only for a new deepest; the lanes
    // are looked at one by one only where one of them goes deeper, rarely after a few groups)
    if (simd::any(o.overlap > deepest.ratio * o.smaller_radius)) {
      alignas(64) double overlap[n], r_min[n];
      simd::store(o.overlap, overlap);
      simd::store(o.smaller_radius, r_min);
      for (std::size_t l = 0; l < n; ++l)
        if (overlap[l] > deepest.ratio * r_min[l])
          deepest = {overlap[l] / r_min[l], w.pi[k + l], w.pj[k + l]};
    }
  }

  // A kernel call over the entries [k0, end) of the list, evaluated whole chunks at a time
  // (run_kernel_to), so that one thread can run it block by block ahead of the force sums
  // (steps_in_waves): its view of the state, its outputs, how far it has got and its sums.
  struct KernelRun {
    KernelView w;
    Mat2 h;
    double *pf, *pft;       // the entries' forces and tangential forces (pointers taken once)
    std::size_t next, end;  // next: the first entry not yet evaluated (a chunk's start)
    DeepestContact deepest{};
    bool coincident = false;
    std::size_t ci = 0, cj = 0;
  };
  KernelRun kernel_run(std::size_t k0, std::size_t k1, double step, const Mat2& h, const Mat2& l) {
    KernelRun r{{law_,
                 h(0, 0),
                 h(0, 1),
                 h(1, 0),
                 h(1, 1),
                 l(0, 0),
                 l(0, 1),
                 l(1, 0),
                 l(1, 1),
                 step,
                 pairs_.i.data(),
                 pairs_.j.data(),
                 pair_image_.data(),
                 doubles(p_.s),
                 doubles(p_.v),
                 p_.radius.data(),
                 pair_mass_.data(),
                 pair_sqrt_mass_.data(),
                 nullptr,
                 nullptr,
                 nullptr,
                 history_ptr(),
                 records_.data(),
                 reads_slip_rate(law_),
                 p_.size()},
                h,
                doubles(pair_force_),
                nullptr,
                k0,
                k1};
    if constexpr (rotating) {
      r.w.omega = p_.angular.omega.data();
      r.pft = pair_ft_.data();
    }
    if constexpr (rotating && !increments_from_velocity) {
      r.w.dr = doubles(step_data_.angular.dr);
      r.w.dtheta = step_data_.angular.dtheta.data();
    }
    return r;
  }
  // Evaluates whole chunks until the run has passed entry k (or its end).
  template <bool Advance>
  void run_kernel_to(KernelRun& r, std::size_t k) {
    // (locals: the kernel's stores through pf could alias the run's members, which the
    // compiler would then read again after every store)
    const KernelView w = r.w;
    double* const pf = r.pf;
    double* const pft = r.pft;
    DeepestContact deepest = r.deepest;
    std::size_t c0 = r.next;
    for (; c0 < k && c0 < r.end; c0 += virial_chunk) {
      const std::size_t c1 = std::min(c0 + virial_chunk, r.end);
      KernelSums<Lanes> vector_sums;
      KernelSums<double> tail_sums;
      std::size_t e = c0;
      if constexpr (vectorised)
        for (; e + lanes <= c1; e += lanes)
          take_lanes<Lanes, Advance>(w, e, pf, pft, vector_sums, deepest);
      for (; e < c1; ++e) take_lanes<double, Advance>(w, e, pf, pft, tail_sums, deepest);
      if constexpr (sums_virial)
        chunk_virial_[c0 / virial_chunk] = {
            simd::sum(vector_sums.vxx) + tail_sums.vxx, simd::sum(vector_sums.vxy) + tail_sums.vxy,
            simd::sum(vector_sums.vyx) + tail_sums.vyx, simd::sum(vector_sums.vyy) + tail_sums.vyy};
      if (simd::sum(vector_sums.undefined) + tail_sums.undefined > 0.0) [[unlikely]]
        find_coincident(r, c0, c1);
    }
    r.next = std::min(c0, r.end);
    r.deepest = deepest;
  }
  // A chunk with a lane that has no normal: its first pair at zero distance (or not finite),
  // found while its discs are as the kernel saw them (a wave corrects them soon after).
  [[gnu::noinline, gnu::cold]] void find_coincident(KernelRun& r, std::size_t c0,
                                                    std::size_t c1) const {
    if (r.coincident) return;
    for (std::size_t e = c0; e < c1; ++e) {
      const auto i = pairs_.i[e], j = pairs_.j[e];
      const double d2 = (r.h * (p_.s[j] - p_.s[i] + pairs_.shift[e])).squaredNorm();
      const double reach = p_.radius[i] + p_.radius[j];
      if (!(d2 >= reach * reach) && !(d2 > 0.0)) {
        r.coincident = true, r.ci = i, r.cj = j;
        return;
      }
    }
  }
  // The rest of the run, then its sums into `acc`: the deepest contact, and the first pair
  // with no normal if a lane met one.
  template <bool Advance>
  void finish_kernel(KernelRun& r, ContactSums& acc) {
    run_kernel_to<Advance>(r, r.end);
    acc = ContactSums{r.deepest, r.coincident, r.ci, r.cj};
  }
  template <bool Advance>
  void contact_kernel(std::size_t k0, std::size_t k1, double step, const Mat2& h, const Mat2& l,
                      ContactSums& acc) {
    KernelRun r = kernel_run(k0, k1, step, h, l);
    finish_kernel<Advance>(r, acc);
  }

  // A 2-vector array as its doubles (x0 y0 x1 y1 ...), without dereferencing an empty one.
  static double* doubles(std::vector<Vec2>& a) { return reinterpret_cast<double*>(a.data()); }
  static const double* doubles(const std::vector<Vec2>& a) {
    return reinterpret_cast<const double*>(a.data());
  }

  History* history_ptr() {
    if constexpr (stores_history)
      return history_.data();
    else
      return nullptr;
  }

  [[noreturn]] static void throw_coincident(std::size_t i, std::size_t j) {
    std::ostringstream m;
    m << "discs " << i << " and " << j
      << " have the same position: the contact normal is undefined";
    throw BlowUp(m.str());  // (a state no longer sound: the runner keeps its last good one)
  }

  Law law_;
  Cell cell_;
  Search search_;
  ParticleState p_;
  typename Step::template Data<rotating> step_data_{};
  PairList pairs_, new_pairs_;  // (new_pairs_: where the law keeps a history to carry over)
  [[no_unique_address]] HistoryStore history_{};
  [[no_unique_address]] HistoryStore new_history_{};
  std::vector<DiscRecord> records_;  ///< packed_records: the discs' kinematics, per evaluation
  std::vector<Vec2> pair_force_;
  std::vector<std::uint8_t> pair_image_;  ///< each entry's image shift, coded (prepare_gather)
  std::vector<double> pair_mass_, pair_sqrt_mass_;  ///< m_ij and sqrt(m_ij) per list entry
  int threads_ = 1;
  std::vector<ContactSums> sums_ = std::vector<ContactSums>(1);  ///< per thread of the team
  parallel::Barrier team_barrier_;  ///< the end of a team's contacts (parallel::Barrier)
  parallel::Balance disc_split_, entry_split_;  ///< a team's blocks (steps_in_team)
  // One level of a round: its kernel run, and how far it has predicted, evaluated (whole
  // chunks) and corrected.
  struct Wave {
    KernelRun run;
    std::size_t predicted = 0, chunks = 0, corrected = 0;
  };
  // What the two threads of a round on a team (wave_pair) tell each other, per level: the
  // first disc thread 1 has predicted (its predicted discs are [that, n)) and the entries
  // thread 0's kernel has evaluated ([0, that)), each published after what it counts was
  // written; whether the round is to be undone; and the split (thread 1's first disc and
  // entry). A copy is a new exchange (a round's state is not copied).
  struct WaveExchange {
    struct alignas(64) Line {
      std::atomic<std::size_t> value{0};
    };
    std::unique_ptr<Line[]> down_predicted, up_evaluated;  // (one per level)
    alignas(64) std::atomic<bool> undo{false};
    std::size_t levels = 0, disc = 0, entry = 0;
    void reserve(std::size_t n) {  // (levels for a round of n steps; outside the sweeps)
      if (n <= levels) return;
      down_predicted = std::make_unique<Line[]>(n);
      up_evaluated = std::make_unique<Line[]>(n);
      levels = n;
    }
    WaveExchange() = default;
    WaveExchange(const WaveExchange&) noexcept {}
    WaveExchange& operator=(const WaveExchange&) noexcept { return *this; }
  };
  std::size_t wave_setting_ = automatic;  ///< set_wavefront
  std::vector<Wave> waves_, down_waves_;  ///< a round's levels (down: a team's thread 1)
  WaveExchange exchange_;
  RoundStart round_;
  WaveCounts wave_counts_;
  WaveTrial trial_;
  std::size_t built_at_ = 0;                     ///< the step of the list's latest build
  std::size_t list_life_ = std::size_t(-1) / 2;  ///< steps between its two latest (long at first)
  std::size_t team_ = 1;  ///< the size of the last team (set by its thread 0)
  /// each entry's tangential force (rotating scenes), and the index that gathers the entries
  std::conditional_t<rotating, std::vector<double>, detail::NoStorage> pair_ft_;
  PairGather gather_;
  std::vector<std::array<double, 4>> chunk_virial_;  ///< each chunk's virial, xx xy yx yy
  /// a deforming cell's: each chunk's kinetic stress (KineticStress), summed by its team
  std::conditional_t<Cell::deforming, KineticStress::Sums, detail::NoStorage> kinetic_;
  Mat2 contact_virial_ = Mat2::Zero();
  DeepestContact deepest_;
  double dt_;
  double time_ = 0.0;
  std::size_t steps_ = 0;
};

}  // namespace gdem
