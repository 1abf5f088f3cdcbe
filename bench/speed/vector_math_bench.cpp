// The vector math the kernel needs (exp, log1p, expm1, sin and cos on eight
// floats), Google Highway's contrib/math against SLEEF's AVX2 functions, as
// Google Benchmark cases:
//   build/dtracer_vector_math [--benchmark_filter=...]
// Each case is one chain of dependent calls, so the time per call is its
// latency (the kernel's calls sit on its critical path). Measured in
// docs/performance.md ("The kernel's vectors"), which chose Highway.
#include <benchmark/benchmark.h>
#include <sleef.h>

#include <hwy/contrib/math/math-inl.h>

#include "core/sampling/simd.h"

namespace dtracer {
namespace {

using namespace simd;

// x stays within (0, 1) however many calls: every function is on its fast path.
template <class F>
void run(benchmark::State& state, F f) {
  Floats x = hn::Iota(DF(), 0.05f) * splat(0.1f);
  for (auto _ : state) {
    x = abs(f(x)) * splat(0.5f) + splat(0.01f);
    benchmark::DoNotOptimize(x.raw);
  }
  state.SetItemsProcessed(state.iterations() * kLanes);
}

Floats sleef(__m256 v) {
  return Floats{v};
}

void BM_ExpHighway(benchmark::State& s) {
  run(s, [](Floats x) { return hn::Exp(DF(), -x); });
}
void BM_ExpSleef(benchmark::State& s) {
  run(s, [](Floats x) { return sleef(Sleef_expf8_u10avx2((-x).raw)); });
}
void BM_Log1pHighway(benchmark::State& s) {
  run(s, [](Floats x) { return hn::Log1p(DF(), -x); });
}
void BM_Log1pSleef(benchmark::State& s) {
  run(s, [](Floats x) { return sleef(Sleef_log1pf8_u10avx2((-x).raw)); });
}
void BM_Expm1Highway(benchmark::State& s) {
  run(s, [](Floats x) { return hn::Expm1(DF(), -x); });
}
void BM_Expm1Sleef(benchmark::State& s) {
  run(s, [](Floats x) { return sleef(Sleef_expm1f8_u10avx2((-x).raw)); });
}
void BM_SinCosHighway(benchmark::State& s) {
  run(s, [](Floats x) { return hn::Sin(DF(), x) + hn::Cos(DF(), x); });
}
void BM_SinCosSleef(benchmark::State& s) {
  run(s, [](Floats x) {
    const Sleef___m256_2 r = Sleef_sincosf8_u10avx2(x.raw);
    return sleef(r.x) + sleef(r.y);
  });
}
BENCHMARK(BM_ExpHighway);
BENCHMARK(BM_ExpSleef);
BENCHMARK(BM_Log1pHighway);
BENCHMARK(BM_Log1pSleef);
BENCHMARK(BM_Expm1Highway);
BENCHMARK(BM_Expm1Sleef);
BENCHMARK(BM_SinCosHighway);
BENCHMARK(BM_SinCosSleef);

}  // namespace
}  // namespace dtracer

BENCHMARK_MAIN();
