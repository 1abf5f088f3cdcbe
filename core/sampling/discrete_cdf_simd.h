// DiscreteCdf::sample for a packet's lanes at once, each lane from its own
// distribution of the table: the one implementation (DiscreteCdf::sample
// runs it on one lane). Only for translation units built for the kernel's
// target (core/sampling, core/render).
#pragma once

#include "core/sampling/discrete_cdf.h"
#include "core/sampling/simd.h"

namespace dtracer {

struct CdfSampleLanes {
  simd::Ints index;  // within the lane's distribution
  simd::Floats pmf, remapped_u;
};

// The interval of lane i's distribution that holds u[i], found by a
// branchless binary search over the table (gathers): the last entry <= u
// starts it, so an empty interval is never picked. Lanes whose
// distributions have fewer entries finish early and keep their answer.
inline CdfSampleLanes sample_cdf(const DiscreteCdf::Table& table, simd::Ints distribution,
                                 simd::Floats u) {
  using namespace simd;
  constexpr float kOneMinusEpsilon = 0x1.fffffep-1f;
  const DI di;
  u = min(max(u, zero()), splat(kOneMinusEpsilon));
  const Ints begin = lookup(table.begin, distribution);
  // The answer lies in [first, first + candidates) and cdf[first] <= u.
  Ints first = begin;
  Ints candidates = lookup(table.size, distribution);
  const Ints one = hn::Set(di, 1);
  while (!hn::AllFalse(di, hn::Gt(candidates, one))) {
    const Ints half = hn::ShiftRight<1>(candidates);
    const Mask above = hn::Le(hn::GatherIndex(DF(), table.cdf, first + half), u);
    first = hn::IfThenElse(hn::RebindMask(di, above), first + half, first);
    candidates = candidates - half;
  }
  Floats low, high;
  load_pairs(table.cdf, first, low, high);
  const Floats width = high - low;
  return {first - begin, width, min((u - low) / width, splat(kOneMinusEpsilon))};
}

}  // namespace dtracer
