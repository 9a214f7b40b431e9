// Micro-benchmarks of the other parts of a step: each stepper's predict + correct per disc,
// and one neighbour-list build per disc, for each search.
#include <benchmark/benchmark.h>

#include <random>

#include "gdem/catalogue.hpp"

using namespace gdem;

namespace {

template <bool R>
Particles<R> random_gas(std::size_t n, double& side) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Particles<R> p;
  double area = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = 0.125 + 0.125 * u(rng);
    p.add(Vec2(u(rng), u(rng)), r, 1.0);
    p.v.back() = Vec2(u(rng) - 0.5, u(rng) - 0.5);
    p.f.back() = Vec2(u(rng) - 0.5, u(rng) - 0.5);
    area += pi * r * r;
  }
  side = std::sqrt(1.2 * area);
  return p;
}

/// predict + correct of one stepper, ns per disc (no forces: the integration alone).
template <class Step, bool Rotating>
void stepper(benchmark::State& state) {
  double side = 0.0;
  auto p = random_gas<Rotating>(std::size_t(state.range(0)), side);
  typename Step::template Data<Rotating> d;
  Step::initialise(p, d, 1e-5);
  if constexpr (requires { Step::wants_jerk; })
    Step::set_jerk(d, std::vector<Vec2>(p.size(), Vec2::Zero()),
                   std::vector<double>(p.size(), 0.0));
  const Mat2 hi = Mat2::Identity() / side;
  for (auto _ : state) {
    Step::predict(p, d, 1e-5, hi);
    Step::correct(p, d, 1e-5, hi);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * state.range(0));
}

/// One build of the pair list of a dense random assembly, ns per disc.
template <class Search>
void rebuild(benchmark::State& state) {
  double side = 0.0;
  const auto p = random_gas<false>(std::size_t(state.range(0)), side);
  const Mat2 h = side * Mat2::Identity();
  Search search = [] {
    if constexpr (std::is_same_v<Search, search::VerletList>)
      return search::VerletList(0.025);
    else
      return Search{};
  }();
  PairList list;
  for (auto _ : state) {
    search.build(p.s, p.radius, h, list);
    benchmark::DoNotOptimize(list.i.data());
  }
  state.SetItemsProcessed(std::int64_t(state.iterations()) * state.range(0));
  state.counters["pairs"] = double(list.size());
}

}  // namespace

BENCHMARK_TEMPLATE(stepper, integrate::Gear3, false)->Arg(5041);
BENCHMARK_TEMPLATE(stepper, integrate::Gear3, true)->Arg(5041);
BENCHMARK_TEMPLATE(stepper, integrate::VelocityVerlet, false)->Arg(5041);
BENCHMARK_TEMPLATE(stepper, integrate::VelocityVerlet, true)->Arg(5041);
BENCHMARK_TEMPLATE(stepper, integrate::SymplecticEuler, false)->Arg(5041);
BENCHMARK_TEMPLATE(stepper, integrate::SymplecticEuler, true)->Arg(5041);
BENCHMARK_TEMPLATE(rebuild, search::CellList)->Arg(5041);
BENCHMARK_TEMPLATE(rebuild, search::VerletList)->Arg(5041);
BENCHMARK_TEMPLATE(rebuild, search::BruteForce)->Arg(1024);

BENCHMARK_MAIN();
