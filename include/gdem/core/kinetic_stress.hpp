// The kinetic part of the stress, sum_i m_i v_i (x) v_i, summed in one fixed order whoever
// forms it: a deforming cell's team inside the steppers' fused pass, a team after its correct,
// or one thread over every disc.
#pragma once

#include <cstddef>
#include <vector>

#include "gdem/core/particles.hpp"
#include "gdem/core/simd.hpp"
#include "gdem/core/types.hpp"

namespace gdem {

/// The discs go in chunks of `chunk`, each chunk summed in 8 lanes laid out as four discs'
/// 2-vectors (x0 y0 x1 y1 ...): disc i's m vx vx and m vy vy in lanes 2 (i % 4) and
/// 2 (i % 4) + 1 of `diag`, m vx vy and m vy vx in the same lanes of `cross`. The chunks' sums
/// are added in chunk order and the lanes in lane order at the end (`total`). So any split of
/// the discs into blocks of whole chunks (a team's, whatever their sizes) gives the same bits,
/// and the running sum is 16 independent chains instead of one chain of N dependent additions.
///
/// `Adder` is the hook a stepper's fused pass calls with each disc's corrected velocity
/// (gdem::FusesSteps): four discs at a time where the pass holds them in a vector
/// (simd::Pairs4), one at a time otherwise. Both forms do the same operations lane by lane.
struct KineticStress {
  static constexpr std::size_t chunk = 64;
  using Lanes = double __attribute__((vector_size(8 * sizeof(double))));
  /// One chunk's sums.
  struct Sum {
    Lanes diag{}, cross{};
  };
  using Sums = std::vector<Sum>;

  static std::size_t chunks(std::size_t n) { return (n + chunk - 1) / chunk; }

  /// Sums the velocities it is given into `sums[i / chunk]` (each chunk it sees from its
  /// start, in disc order; `finish` writes the last one).
  class Adder {
   public:
    /// `sums` holds chunks `first`, `first` + 1, ...
    Adder(const double* mass, Sum* sums, std::size_t first = 0)
        : mass_(mass), sums_(sums), first_(first) {}
    /// Discs i .. i + g.size() - 1, their velocities as x0 y0 x1 y1 ... (zero past them;
    /// Group is simd::Pairs4, with AVX-512).
    template <class Group, class V>  // (V: simd::Doubles)
    void operator()(std::size_t i, const Group& g, const V& v) {
      enter(i);
      const V mv = g.spread(mass_ + i) * v;
      acc_.diag = acc_.diag + mv * v;
      acc_.cross = acc_.cross + mv * Group::swapped(v);
    }
    /// Disc i alone.
    void operator()(std::size_t i, const Vec2& v) {
      enter(i);
      const std::size_t l = 2 * (i % 4);
      const double mx = mass_[i] * v.x(), my = mass_[i] * v.y();
      acc_.diag[l] = acc_.diag[l] + mx * v.x();
      acc_.diag[l + 1] = acc_.diag[l + 1] + my * v.y();
      acc_.cross[l] = acc_.cross[l] + mx * v.y();
      acc_.cross[l + 1] = acc_.cross[l + 1] + my * v.x();
    }
    void finish() {
      if (current_ != none) sums_[current_ - first_] = acc_;
      current_ = none;
    }

   private:
    static constexpr std::size_t none = std::size_t(-1);
    void enter(std::size_t i) {
      if (i / chunk == current_) return;
      finish();
      current_ = i / chunk;
      acc_ = Sum{};
    }
    const double* mass_;
    Sum* sums_;
    std::size_t first_, current_ = none;
    Sum acc_;
  };

  /// The sums of discs [r.begin, r.end) (r.begin a multiple of `chunk`) into `sums`, which
  /// holds chunks `first` on, in the form the steppers' passes offer them: four discs to a
  /// vector with AVX-512.
  template <bool R>
  static void add(const Particles<R>& p, DiscRange r, Sum* sums, std::size_t first = 0) {
    Adder adder(p.mass.data(), sums, first);
    const std::size_t n = r.end_of(p.size());
    if constexpr (simd::transposes) {
      const double* const v = p.v.data()->data();
      for (std::size_t i = r.begin; i < n; i += 4) {
        const simd::Pairs4 g(n - i);
        adder(i, g, g.load(v + 2 * i));
      }
    } else {
      for (std::size_t i = r.begin; i < n; ++i) adder(i, p.v[i]);
    }
    adder.finish();
  }

  /// sum_i m_i v_i (x) v_i from the chunks' sums.
  static Mat2 total(const Sum* sums, std::size_t count) {
    Sum t;
    for (std::size_t k = 0; k < count; ++k) {
      t.diag = t.diag + sums[k].diag;
      t.cross = t.cross + sums[k].cross;
    }
    return tensor(t);
  }

  /// The same of every disc, the same bits as `total` of any team's sums.
  template <bool R>
  static Mat2 of(const Particles<R>& p) {
    Sum t, one;
    for (std::size_t c = 0; c < chunks(p.size()); ++c) {
      add(p, DiscRange{c * chunk, (c + 1) * chunk}, &one, c);
      t.diag = t.diag + one.diag;
      t.cross = t.cross + one.cross;
    }
    return tensor(t);
  }

 private:
  static Mat2 tensor(const Sum& t) {
    double xx = 0.0, xy = 0.0, yy = 0.0;
    for (std::size_t l = 0; l < 8; l += 2) {
      xx += t.diag[l];
      yy += t.diag[l + 1];
      xy += t.cross[l];
    }
    Mat2 k;
    k << xx, xy, xy, yy;  // (symmetric)
    return k;
  }
};

}  // namespace gdem
