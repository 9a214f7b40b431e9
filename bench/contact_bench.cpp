// Micro-benchmarks of one contact evaluation per law, alone and inside a whole step, so
// that the cost of friction (history, torque, rotation) is visible.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "gdem/catalogue.hpp"

using namespace gdem;

namespace {

// Kinematics of many touching pairs, so that the kernel cannot be folded into a constant.
std::vector<ContactKinematics> sample_kinematics(std::size_t n) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<ContactKinematics> k(n);
  for (auto& x : k) {
    x = {1e-3 * u(rng), u(rng) - 0.5, u(rng) - 0.5, 0.02 + 0.05 * u(rng), 1e-5 * (u(rng) - 0.5)};
    x.sqrt_reduced_mass = std::sqrt(x.reduced_mass);
  }
  return k;
}

/// The law's kernel alone: ns per contact evaluation (normal, then tangential).
template <class Law>
void contact_kernel(benchmark::State& state) {
  const Law law{};
  const auto kin = sample_kinematics(4096);
  std::vector<typename Law::History> hist(kin.size());
  for (auto _ : state) {
    double sum = 0.0;
    for (std::size_t i = 0; i < kin.size(); ++i) {
      const auto c = law.evaluate(kin[i], hist[i]);
      sum += c.fn + c.ft;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(kin.size()));
}

/// The same law in the vectorised kernel's form (VectorisedLaw): simd::width contacts per
/// call, one per lane (8 with AVX-512, 2 with SSE2); ns per contact. The kinematics are the
/// scalar benchmark's, in lanes.
template <class Law>
void contact_kernel_lanes(benchmark::State& state) {
  static_assert(VectorisedLaw<Law>);
  using D = simd::Doubles;
  constexpr std::size_t w = simd::width;
  const Law law{};
  const auto kin = sample_kinematics(4096);
  std::vector<ContactKinematicsOf<D>> lanes(kin.size() / w);
  for (std::size_t g = 0; g < lanes.size(); ++g) {
    auto& x = lanes[g];
    x = {D{}, D{}, D{}, D{}};
    for (std::size_t l = 0; l < w; ++l) {
      const auto& k = kin[g * w + l];
      x.overlap[l] = k.overlap;
      x.overlap_rate[l] = k.overlap_rate;
      x.slip_rate[l] = k.slip_rate;
      x.reduced_mass[l] = k.reduced_mass;
      x.slip[l] = k.slip;
      x.sqrt_reduced_mass[l] = k.sqrt_reduced_mass;
    }
  }
  std::vector<HistoryOfT<Law, D>> hist(lanes.size());
  for (auto _ : state) {
    D sum{};
    for (std::size_t g = 0; g < lanes.size(); ++g) {
      const auto c = law.evaluate(lanes[g], hist[g]);
      sum += c.fn + c.ft;
    }
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(kin.size()));
}

/// A whole step of a dense random assembly (void ratio 0.2, diameters in [0.25, 0.5]) in a
/// fixed cell, velocity Verlet, Verlet list: ns per contact, integration included.
template <class Law>
void dense_step(benchmark::State& state) {
  using Sim = Simulation<Law, integrate::VelocityVerlet, cell::Fixed, search::VerletList>;
  const std::size_t n = std::size_t(state.range(0));
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Particles<Sim::rotating> p;
  double area = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = 0.125 + 0.125 * u(rng);
    p.add(Vec2(u(rng), u(rng)), r, 1.0);
    area += pi * r * r;
  }
  const double side = std::sqrt(1.2 * area);
  Sim sim(Law{}, cell::Fixed(side * Mat2::Identity()), search::VerletList(0.025), std::move(p),
          1e-5);
  sim.run(10);
  std::size_t contacts = 0;
  sim.for_each_contact([&](auto, auto, const auto&, const auto&) { ++contacts; });
  for (auto _ : state) sim.step();
  state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(contacts));
  state.counters["contacts"] = double(contacts);
  state.counters["particle_steps_per_s"] =
      benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

BENCHMARK_TEMPLATE(contact_kernel, contact::LinearFrictionless);
BENCHMARK_TEMPLATE(contact_kernel, contact::LinearFrictional);
BENCHMARK_TEMPLATE(contact_kernel_lanes, contact::LinearFrictionless);
BENCHMARK_TEMPLATE(contact_kernel_lanes, contact::LinearFrictional);
BENCHMARK_TEMPLATE(dense_step, contact::LinearFrictionless)->Arg(1024)->Arg(5041);
BENCHMARK_TEMPLATE(dense_step, contact::LinearFrictional)->Arg(1024)->Arg(5041);
