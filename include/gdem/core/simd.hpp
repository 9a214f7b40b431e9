// Lanes of doubles for the contact kernel: one type for one contact (double) and one for
// `simd::width` contacts at once (a GCC/Clang vector), with the few operations a contact
// law needs written once for both.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace gdem::simd {

/// Contacts per vector: as wide as the instruction set the code is compiled for (AVX-512: 8,
/// AVX: 4, otherwise 2, one SSE2 register on x86-64). A build for the machine it runs on
/// (-march=native, GDEM_NATIVE) gets the widest.
#if defined(__AVX512F__)
inline constexpr std::size_t width = 8;
#elif defined(__AVX__)
inline constexpr std::size_t width = 4;
#else
inline constexpr std::size_t width = 2;
#endif

/// `width` doubles, element-wise arithmetic (with doubles broadcast), comparisons giving
/// masks, `v[l]` for lane l.
using Doubles = double __attribute__((vector_size(width * sizeof(double))));

/// Whether T is a vector of lanes (simd::Doubles) rather than one contact's double.
template <class T>
inline constexpr bool is_vector = !std::is_same_v<T, double>;

/// T filled with x.
template <class T>
inline T broadcast(double x) {
  if constexpr (is_vector<T>)
    return T{} + x;
  else
    return x;
}

/// mask ? a : b, lane by lane (a mask is `bool` for double, a comparison's result for a
/// vector). Both sides are always computed: write laws so that every lane's arithmetic is
/// harmless (no branch, so no division that only some lanes would take).
template <class M, class T>
inline T select(const M& mask, const T& a, const T& b) {
  return mask ? a : b;
}

template <class T>
inline T max(const T& a, const T& b) {
  return select(a > b, a, b);
}
template <class T>
inline T min(const T& a, const T& b) {
  return select(a < b, a, b);
}

/// Lane-wise square root (vector instructions where the lanes fill a register).
template <class T>
inline T sqrt(const T& x) {
  if constexpr (!is_vector<T>) {
    return std::sqrt(x);
  } else {
#if defined(__AVX512F__)
    return T(_mm512_mask_sqrt_pd(__m512d(x), 0xff, __m512d(x)));  // (unmasked: a GCC warning)
#elif defined(__AVX__)
    return T(_mm256_sqrt_pd(__m256d(x)));
#elif defined(__SSE2__)
    return T(_mm_sqrt_pd(__m128d(x)));
#else
    T r;
    for (std::size_t l = 0; l < width; ++l) r[l] = std::sqrt(x[l]);
    return r;
#endif
  }
}

/// Lane-wise 1 / sqrt(x) for x > 0. With AVX-512: the 14-bit estimate (vrsqrt14pd) and two
/// Newton steps, within 2 ulp of the correctly rounded value and without a division;
/// elsewhere 1 / sqrt(x).
template <class T>
inline T rsqrt(const T& x) {
#if defined(__AVX512F__)
  if constexpr (is_vector<T>) {
    T y = T(_mm512_mask_rsqrt14_pd(__m512d(x), 0xff, __m512d(x)));
    const T half_x = 0.5 * x;
    y = y * (1.5 - half_x * y * y);
    return y * (1.5 - half_x * y * y);
  }
#endif
  return 1.0 / simd::sqrt(x);
}

/// Whether 8-double records can be loaded whole and transposed into lanes (AVX-512).
#if defined(__AVX512F__)
inline constexpr bool transposes = true;
// The masked forms of the intrinsics (all lanes set) are used where the plain ones start
// from _mm512_undefined_pd, which GCC 12 reports as an uninitialised read.

/// One 64-byte row (aligned), opaque to the optimiser: GCC would otherwise fold the loads
/// and shuffles of transpose8 back into eight-way gathers (vgatherdpd), several times slower
/// here. (As a value: made opaque in place in an array, GCC 12 also stored each of the j
/// ends' rows to the stack, eight dead stores per lane group: removed, 1.016.)
inline __m512d load_opaque(const double* row) {
  __m512d r = _mm512_load_pd(row);
  __asm__("" : "+v"(r));
  return r;
}
/// Rows r[0..7] (8 doubles each, 64-byte aligned) transposed: column c = lane l of row l's
/// double c, written to cols[c]. Three stages of 8 shuffles.
inline void transpose8(const double* const rows[8], Doubles cols[8]) {
  const __m512d r[8] = {load_opaque(rows[0]), load_opaque(rows[1]), load_opaque(rows[2]),
                        load_opaque(rows[3]), load_opaque(rows[4]), load_opaque(rows[5]),
                        load_opaque(rows[6]), load_opaque(rows[7])};
  __m512d t[8], u[8];
  for (int p = 0; p < 4; ++p) {
    t[2 * p] = _mm512_mask_unpacklo_pd(r[2 * p], 0xff, r[2 * p], r[2 * p + 1]);
    t[2 * p + 1] = _mm512_mask_unpackhi_pd(r[2 * p], 0xff, r[2 * p], r[2 * p + 1]);
  }
  for (int h = 0; h < 2; ++h) {  // rows 0-3, then 4-7
    u[4 * h + 0] = _mm512_mask_shuffle_f64x2(t[4 * h + 0], 0xff, t[4 * h + 0], t[4 * h + 2], 0x88);
    u[4 * h + 1] = _mm512_mask_shuffle_f64x2(t[4 * h + 0], 0xff, t[4 * h + 0], t[4 * h + 2], 0xDD);
    u[4 * h + 2] = _mm512_mask_shuffle_f64x2(t[4 * h + 1], 0xff, t[4 * h + 1], t[4 * h + 3], 0x88);
    u[4 * h + 3] = _mm512_mask_shuffle_f64x2(t[4 * h + 1], 0xff, t[4 * h + 1], t[4 * h + 3], 0xDD);
  }
  cols[0] = Doubles(_mm512_mask_shuffle_f64x2(u[0], 0xff, u[0], u[4], 0x88));
  cols[4] = Doubles(_mm512_mask_shuffle_f64x2(u[0], 0xff, u[0], u[4], 0xDD));
  cols[2] = Doubles(_mm512_mask_shuffle_f64x2(u[1], 0xff, u[1], u[5], 0x88));
  cols[6] = Doubles(_mm512_mask_shuffle_f64x2(u[1], 0xff, u[1], u[5], 0xDD));
  cols[1] = Doubles(_mm512_mask_shuffle_f64x2(u[2], 0xff, u[2], u[6], 0x88));
  cols[5] = Doubles(_mm512_mask_shuffle_f64x2(u[2], 0xff, u[2], u[6], 0xDD));
  cols[3] = Doubles(_mm512_mask_shuffle_f64x2(u[3], 0xff, u[3], u[7], 0x88));
  cols[7] = Doubles(_mm512_mask_shuffle_f64x2(u[3], 0xff, u[3], u[7], 0xDD));
}

/// Lane l = base[idx[l] * stride + c]: eight scalar loads put in place one by one (the
/// hardware gather, vgatherdpd, is slower here; the empty asm keeps GCC from making one).
inline Doubles gather8(const double* base, const std::uint32_t* idx, std::size_t stride,
                       std::size_t c) {
  __m128d q[4];
  for (int p = 0; p < 4; ++p) {
    q[p] = _mm_loadh_pd(_mm_load_sd(base + std::size_t(idx[2 * p]) * stride + c),
                        base + std::size_t(idx[2 * p + 1]) * stride + c);
    __asm__("" : "+x"(q[p]));
  }
  const __m256d lo = _mm256_insertf128_pd(_mm256_castpd128_pd256(q[0]), q[1], 1);
  const __m256d hi = _mm256_insertf128_pd(_mm256_castpd128_pd256(q[2]), q[3], 1);
  const __m512d z = _mm512_setzero_pd();
  const __m512d low = _mm512_mask_insertf64x4(z, 0xff, z, lo, 0);
  return Doubles(_mm512_mask_insertf64x4(low, 0xff, low, hi, 1));
}

/// Lanes taken from a window of 8 consecutive discs, first .. first + 7: lane l is disc
/// idx[l] (first <= idx[l] < first + 8). One permutation per field where a transpose of the
/// discs' records takes three stages of shuffles.
struct Window8 {
  __m512i at;  // idx[l] - first, one 64-bit index per lane
  Window8(const std::uint32_t* idx, std::uint32_t first)
      : at(_mm512_maskz_cvtepu32_epi64(
            0xff, _mm256_sub_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(idx)),
                                   _mm256_set1_epi32(static_cast<int>(first))))) {}
  /// Lane l = base[idx[l]], with base pointing at disc `first` (8 doubles read).
  Doubles take(const double* base) const {
    return Doubles(_mm512_maskz_permutexvar_pd(0xff, at, _mm512_loadu_pd(base)));
  }
  /// x and y of interleaved pairs (x0 y0 x1 y1 ...), base pointing at disc `first`'s x (16
  /// doubles read).
  void take_xy(const double* base, Doubles& x, Doubles& y) const {
    const __m512d lo = _mm512_loadu_pd(base), hi = _mm512_loadu_pd(base + 8);
    const __m512i ix = _mm512_maskz_slli_epi64(0xff, at, 1);
    x = Doubles(_mm512_permutex2var_pd(lo, ix, hi));
    y = Doubles(_mm512_permutex2var_pd(lo, _mm512_add_epi64(ix, _mm512_set1_epi64(1)), hi));
  }
};

/// The image shifts of 8 entries from their byte codes, (x + 1) | (y + 1) << 2.
inline void image_shift8(const std::uint8_t* code, Doubles& x, Doubles& y) {
  std::uint64_t c8;
  __builtin_memcpy(&c8, code, sizeof c8);
  const __m256i c = _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(static_cast<long long>(c8)));
  const __m256i one = _mm256_set1_epi32(1);
  x = Doubles(_mm512_maskz_cvtepi32_pd(
      0xff, _mm256_sub_epi32(_mm256_and_si256(c, _mm256_set1_epi32(3)), one)));
  y = Doubles(_mm512_maskz_cvtepi32_pd(0xff, _mm256_sub_epi32(_mm256_srli_epi32(c, 2), one)));
}

/// x, y lanes written interleaved (x0 y0 x1 y1 ...) to 16 doubles.
inline void store_interleaved8(const Doubles& x, const Doubles& y, double* xy) {
  const __m512d lo =
      _mm512_mask_unpacklo_pd(__m512d(x), 0xff, __m512d(x), __m512d(y));  // lanes 0 2 4 6 as x y
  const __m512d hi =
      _mm512_mask_unpackhi_pd(__m512d(x), 0xff, __m512d(x), __m512d(y));  // lanes 1 3 5 7
  _mm512_storeu_pd(xy, _mm512_permutex2var_pd(lo, _mm512_set_epi64(11, 10, 3, 2, 9, 8, 1, 0), hi));
  _mm512_storeu_pd(xy + 8,
                   _mm512_permutex2var_pd(lo, _mm512_set_epi64(15, 14, 7, 6, 13, 12, 5, 4), hi));
}

/// One 64-byte record (aligned) of four pairs of doubles: a[0..1], b[0..1], c0 c1, d[0..1],
/// in one store (eight scalar stores made a native frictional step ~3.5 % slower).
inline void store_record(const double* a, const double* b, double c0, double c1, const double* d,
                         double* out) {
  const __m256d lo =
      _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(a)), _mm_loadu_pd(b), 1);
  const __m256d hi =
      _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_set_pd(c1, c0)), _mm_loadu_pd(d), 1);
  const __m512d z = _mm512_setzero_pd();
  const __m512d low = _mm512_mask_insertf64x4(z, 0xff, z, lo, 0);
  _mm512_store_pd(out, _mm512_mask_insertf64x4(low, 0xff, low, hi, 1));
}

/// a * b + c rounded once, whatever the compiler would contract: a pass whose two updates
/// multiply the same product (velocity Verlet's two half kicks in one pass) gets it computed
/// once, and where a hook splits the loop's body one add was contracted and the other not,
/// one ulp off the two passes apart (native build, GCC 12).
inline Doubles fma(const Doubles& a, const Doubles& b, const Doubles& c) {
  return Doubles(_mm512_fmadd_pd(__m512d(a), __m512d(b), __m512d(c)));
}
/// The discs' 2-vectors (x0 y0 x1 y1 ...) four discs to a vector, for the steppers' passes:
/// Eigen's 2-vectors keep a loop to one disc per 128-bit operation. A whole group is loaded
/// and stored plainly, a range's tail with masks (masked stores for every group made native
/// Gear 0.95 of its 2-vector build, against 1.06-1.11 so); the arithmetic is the same, so
/// each disc gets the same result whatever range it is passed in (a team's block, a wave's).
struct Pairs4 {
  __mmask8 pairs, singles;  // the group's lanes: x and y of each disc, and one per disc
  /// Discs i .. i + min(left, 4) - 1.
  explicit Pairs4(std::size_t left)
      : pairs(left >= 4 ? 0xff : __mmask8((1u << (2 * left)) - 1)),
        singles(left >= 4 ? 0x0f : __mmask8((1u << left) - 1)) {}
  /// The group's 2-vectors from p (disc i's x), zero past its discs.
  Doubles load(const double* p) const {
    return Doubles(pairs == 0xff ? _mm512_loadu_pd(p) : _mm512_maskz_loadu_pd(pairs, p));
  }
  void store(double* p, const Doubles& x) const {
    if (pairs == 0xff)
      _mm512_storeu_pd(p, __m512d(x));
    else
      _mm512_mask_storeu_pd(p, pairs, __m512d(x));
  }
  /// One double per disc from p (disc i's), each twice: x0 x0 x1 x1 ...
  Doubles spread(const double* p) const {
    return Doubles(_mm512_maskz_permutexvar_pd(pairs, _mm512_set_epi64(3, 3, 2, 2, 1, 1, 0, 0),
                                               _mm512_maskz_loadu_pd(singles, p)));
  }
  /// One double per disc from p (disc i's) in lanes 0-3, zero past the group's discs and in
  /// lanes 4-7: the form of the discs' angular values (4 lanes of 8 cost what 8 would, and need
  /// no 256-bit instruction set beyond AVX-512F).
  Doubles load_singles(const double* p) const {
    if (singles != 0x0f) return Doubles(_mm512_maskz_loadu_pd(singles, p));
    const __m512d z = _mm512_setzero_pd();  // (zero-extended: no 512-bit load past the group)
    return Doubles(_mm512_mask_insertf64x4(z, 0xff, z, _mm256_loadu_pd(p), 0));
  }
  void store_singles(double* p, const Doubles& x) const {
    if (singles == 0x0f)
      _mm256_storeu_pd(p, _mm512_maskz_extractf64x4_pd(0x0f, __m512d(x), 0));
    else
      _mm512_mask_storeu_pd(p, singles, __m512d(x));
  }
  /// The group's 64-byte records (as store_record's, `out` aligned, one every 8 doubles): disc
  /// l's is a_l, b_l, c0_l, c1_l, d_l, with a, b, d 2-vectors as the group's and c0, c1 singles.
  /// Nine shuffles for four records where store_record takes five for one.
  void store_records(const Doubles& a, const Doubles& b, const Doubles& c0, const Doubles& c1,
                     const Doubles& d, double* out) const {
    const __m512d c = _mm512_permutex2var_pd(  // c0_0 c1_0 c0_1 c1_1 ...
        __m512d(c0), _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0), __m512d(c1));
    const auto pick = [](__m512d x, __m512d y, auto imm) {  // 128-bit lanes of x, x, y, y
      return _mm512_mask_shuffle_f64x2(x, 0xff, x, y, decltype(imm)::value);
    };
    using low = std::integral_constant<int, 0x44>;   // lanes 0 1 of each
    using high = std::integral_constant<int, 0xEE>;  // lanes 2 3
    using even = std::integral_constant<int, 0x88>;  // lanes 0 2 of each
    using odd = std::integral_constant<int, 0xDD>;   // lanes 1 3
    const __m512d ab01 = pick(__m512d(a), __m512d(b), low{}),
                  ab23 = pick(__m512d(a), __m512d(b), high{}), cd01 = pick(c, __m512d(d), low{}),
                  cd23 = pick(c, __m512d(d), high{});
    const __m512d r[4] = {pick(ab01, cd01, even{}), pick(ab01, cd01, odd{}),
                          pick(ab23, cd23, even{}), pick(ab23, cd23, odd{})};
    const std::size_t discs = size();
    for (std::size_t l = 0; l < 4; ++l)
      if (l < discs) _mm512_store_pd(out + 8 * l, r[l]);
  }
  /// Each disc's pair swapped: y0 x0 y1 x1 ...
  static Doubles swapped(const Doubles& x) {
    const __m512d v(x);
    return Doubles(_mm512_mask_permute_pd(v, 0xff, v, 0x55));
  }
  /// How many discs the group holds (1 to 4).
  std::size_t size() const { return std::size_t(__builtin_popcount(singles)); }
};
/// A 2x2 matrix applied to four discs' 2-vectors at once: its diagonal and its
/// anti-diagonal, lane by lane, the second against each pair swapped.
struct PairMatrix {
  Doubles diagonal, cross;
  PairMatrix(double m00, double m01, double m10, double m11) {
    for (std::size_t l = 0; l < width; l += 2) {
      diagonal[l] = m00, diagonal[l + 1] = m11;
      cross[l] = m01, cross[l + 1] = m10;
    }
  }
  Doubles operator*(const Doubles& x) const { return diagonal * x + cross * Pairs4::swapped(x); }
};
#else
inline constexpr bool transposes = false;
// Declared only, for code that names them in branches discarded without AVX-512.
struct Window8 {
  template <class... A>
  Window8(A&&...);
  template <class... A>
  Doubles take(A&&...) const;
  template <class... A>
  void take_xy(A&&...) const;
};
template <class... A>
void transpose8(A&&...);
template <class... A>
Doubles gather8(A&&...);
template <class... A>
void store_record(A&&...);
template <class... A>
void image_shift8(A&&...);
template <class... A>
void store_interleaved8(A&&...);
struct Pairs4 {
  explicit Pairs4(std::size_t);
  template <class... A>
  Doubles load(A&&...) const;
  template <class... A>
  void store(A&&...) const;
  template <class... A>
  Doubles spread(A&&...) const;
  template <class... A>
  Doubles load_singles(A&&...) const;
  template <class... A>
  void store_singles(A&&...) const;
  template <class... A>
  void store_records(A&&...) const;
  static Doubles swapped(const Doubles&);
  std::size_t size() const;
};
Doubles fma(const Doubles&, const Doubles&, const Doubles&);
struct PairMatrix {
  template <class... A>
  PairMatrix(A&&...);
  Doubles operator*(const Doubles&) const;
};
#endif

/// What a pass shows a hook of the four discs of a Pairs4 group it has just moved (and stored):
/// s, v and the step's displacement dr as the group's 2-vectors, the spin w and the step's
/// rotation dtheta one per disc in lanes 0-3 (Pairs4::load_singles). Zero what the scene or the
/// stepper does not have: w without rotation, dr and dtheta where the stepper stores none.
struct Moved4 {
  Doubles s, v, dr, w, dtheta;
};

/// Writes the lanes of x to out[0 .. lanes).
template <class T>
inline void store(const T& x, double* out) {
  if constexpr (is_vector<T>)
    __builtin_memcpy(out, &x, sizeof(T));
  else
    *out = x;
}

/// x, y lanes written interleaved (x0 y0 x1 y1 ...) to 2 * lanes doubles.
template <class T>
inline void store_interleaved(const T& x, const T& y, double* xy) {
  if constexpr (is_vector<T> && transposes) {
    store_interleaved8(x, y, xy);
  } else if constexpr (is_vector<T>) {
    for (std::size_t l = 0; l < width; ++l) {
      xy[2 * l] = x[l];
      xy[2 * l + 1] = y[l];
    }
  } else {
    xy[0] = x;
    xy[1] = y;
  }
}

/// a && b, !a for masks (bool for double, a comparison's result for a vector).
template <class M>
inline M both(const M& a, const M& b) {
  if constexpr (std::is_same_v<M, bool>)
    return a && b;
  else
    return a & b;
}

/// Whether any lane of a mask is set (a mask is `bool` for double, a comparison's result
/// for a vector).
template <class M>
inline bool any(const M& m) {
  if constexpr (std::is_same_v<M, bool>) {
    return m;
  } else {
#if defined(__AVX512F__)
    // one test of the 8 lanes into a mask register (a loop over the lanes extracts each)
    return _mm512_test_epi64_mask(__m512i(m), __m512i(m)) != 0;
#else
    bool r = false;
    for (std::size_t l = 0; l < width; ++l) r |= m[l] != 0;
    return r;
#endif
  }
}

/// The sum of the lanes, in lane order (so a reduction is the same from run to run).
template <class T>
inline double sum(const T& x) {
  if constexpr (is_vector<T>) {
    double s = 0.0;
    for (std::size_t l = 0; l < width; ++l) s += x[l];
    return s;
  } else {
    return x;
  }
}

}  // namespace gdem::simd
