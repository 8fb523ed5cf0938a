// libFuzzer target: ReadPerturbations (docs/development.md, "Sanitizers and fuzzing").
#include "fuzz_util.h"
#include "lhmap/core/perturbation.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return lhmap::fuzz::ReadAsFile(data, size, "perturbations.csv",
                                 [](const std::string& p) { lhmap::ReadPerturbations(p); });
}
