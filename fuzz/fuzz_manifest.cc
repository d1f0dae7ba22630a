// libFuzzer target: a bundle manifest (manifest.json) from the input: Manifest::from_json and,
// for an accepted manifest, to_json and from_json again. Properties: no crash, no sanitizer
// report, no leak; refusals are std::runtime_error; an accepted manifest survives the round trip
// (the same text after a second to_json).
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "stamo/latent/bundle.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  stamo::Manifest m;
  try {
    m = stamo::Manifest::from_json(text, "fuzz/manifest.json");
  } catch (const std::runtime_error&) {
    return 0;  // refused with a message: the expected outcome for most inputs
  }
  const std::string once = m.to_json();
  const stamo::Manifest again = stamo::Manifest::from_json(once, "fuzz/round-trip");
  if (again.to_json() != once) std::abort();
  return 0;
}
