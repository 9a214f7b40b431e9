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
/// 2 (i % 4) + 1 of `diag`, m vx vy in lane 2 (i % 4) of `cross` (a vector's odd lanes of
/// `cross`, m vy vx, are left unread). The chunks' sums are added in chunk order and the
/// lanes in lane order at the end (`total`). So any split of the discs into blocks of whole
/// chunks (a team's, whatever their sizes) gives the same bits, and the running sums are
/// twelve independent chains instead of three chains of N dependent additions.
///
/// `Adder` is the hook a stepper's fused pass calls with each disc's corrected velocity
/// (gdem::FusesSteps): four discs at a time where the pass holds them in a vector
/// (simd::Pairs4), one at a time otherwise. Its two forms, and `add_four` (for the standalone
/// sums of a build without AVX-512), do the same operations lane by lane.
struct KineticStress {
  static constexpr std::size_t chunk = 64;
  /// One chunk's sums: one AVX-512 register each, or eight doubles (GCC keeps a wider
  /// vector than the machine's in memory, and one store and load per update cost a portable
  /// sheared step ~3 %).
#if defined(__AVX512F__)
  struct Sum {
    simd::Doubles diag{}, cross{};
  };
#else
  struct Sum {
    double diag[8] = {}, cross[8] = {};
  };
#endif
  using Sums = std::vector<Sum>;

  static std::size_t chunks(std::size_t n) {
    return (n + chunk - 1) / chunk;
  }

  /// Discs i .. i + g.size() - 1 into `acc`, their velocities v as x0 y0 x1 y1 ... (zero past
  /// them; Group is simd::Pairs4, with AVX-512).
  template <class Group, class V>  // (V: simd::Doubles)
  static void add_group(Sum& acc, const double* mass, std::size_t i, const Group& g, const V& v) {
    const V mv = g.spread(mass + i) * v;
    acc.diag = acc.diag + mv * v;
    acc.cross = acc.cross + mv * Group::swapped(v);
  }
  /// Discs i .. i + 3 from their velocities' doubles v (x_i y_i x_i+1 ...), one at a time.
  static void add_four(Sum& acc, const double* mass, std::size_t i, const double* v) {
    for (std::size_t l = 0; l < 8; l += 2) add_lanes(acc, l, mass[i + l / 2], v[l], v[l + 1]);
  }
  /// Disc i alone.
  static void add_one(Sum& acc, const double* mass, std::size_t i, const Vec2& v) {
    add_lanes(acc, 2 * (i % 4), mass[i], v.x(), v.y());
  }
  /// The lanes l, l + 1 of one disc (cross's lane l + 1, m vy vx, is not read: `tensor`).
  static void add_lanes(Sum& acc, std::size_t l, double m, double vx, double vy) {
    const double mx = m * vx, my = m * vy;
    acc.diag[l] = acc.diag[l] + mx * vx;
    acc.diag[l + 1] = acc.diag[l + 1] + my * vy;
    acc.cross[l] = acc.cross[l] + mx * vy;
  }

  /// The hook: sums the velocities it is shown into `sums[i / chunk]`, each chunk from its
  /// start and in disc order (`finish` writes the last one).
  class Adder {
   public:
    Adder(const double* mass, Sum* sums) : mass_(mass), sums_(sums) {}
    template <class Group, class V>
    void operator()(std::size_t i, const Group& g, const V& v) {
      enter(i);
      add_group(acc_, mass_, i, g, v);
    }
    void operator()(std::size_t i, const Vec2& v) {
      enter(i);
      add_one(acc_, mass_, i, v);
    }
    void finish() {
      if (current_ != none) sums_[current_] = acc_;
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
    std::size_t current_ = none;
    Sum acc_;
  };

  /// The sums of discs [r.begin, r.end) (r.begin a multiple of `chunk`) into `sums`, which
  /// holds chunks `first` on, chunk by chunk: four discs at a time (AVX-512: in a vector, as
  /// the steppers' passes show them), the same operations lane by lane as one disc at a time.
  template <bool R>
  static void add(const Particles<R>& p, DiscRange r, Sum* sums, std::size_t first = 0) {
    const double* const m = p.mass.data();
    const double* const v = reinterpret_cast<const double*>(p.v.data());  // (x0 y0 x1 ...)
    const std::size_t n = r.end_of(p.size());
    for (std::size_t c = r.begin; c < n; c += chunk) {
      const std::size_t end = c + chunk < n ? c + chunk : n;
      Sum acc;
      std::size_t i = c;
      if constexpr (simd::transposes) {
        for (; i < end; i += 4) {
          const simd::Pairs4 g(end - i);
          add_group(acc, m, i, g, g.load(v + 2 * i));
        }
      } else {
        for (; i + 4 <= end; i += 4) add_four(acc, m, i, v + 2 * i);
        for (; i < end; ++i) add_one(acc, m, i, p.v[i]);
      }
      sums[c / chunk - first] = acc;
    }
  }

  /// sum_i m_i v_i (x) v_i from the chunks' sums.
  static Mat2 total(const Sum* sums, std::size_t count) {
    Sum t;
    for (std::size_t k = 0; k < count; ++k) accumulate(t, sums[k]);
    return tensor(t);
  }

  /// The same of every disc, the same bits as `total` of any team's sums.
  template <bool R>
  static Mat2 of(const Particles<R>& p) {
    Sum t, one;
    for (std::size_t c = 0; c < chunks(p.size()); ++c) {
      add(p, DiscRange{c * chunk, (c + 1) * chunk}, &one, c);
      accumulate(t, one);
    }
    return tensor(t);
  }

 private:
  static void accumulate(Sum& t, const Sum& s) {
    for (std::size_t l = 0; l < 8; ++l) {
      t.diag[l] = t.diag[l] + s.diag[l];
      t.cross[l] = t.cross[l] + s.cross[l];
    }
  }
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
