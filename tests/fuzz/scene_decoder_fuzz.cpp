// libFuzzer main for fuzz_scene_decoder (tests/fuzz/fuzz_targets.h); see docs/fuzzing.md.
#include "tests/fuzz/fuzz_targets.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return dtracer::fuzz_scene_decoder(data, size);
}
