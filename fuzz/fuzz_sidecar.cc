// libFuzzer target: a TorchScript encoder's JSON sidecar from the input: TorchScriptSidecar::
// from_json and, for an accepted sidecar, to_json and from_json again. Properties: no crash, no
// sanitizer report, no leak; refusals are std::runtime_error; an accepted sidecar survives the
// round trip (the same text after a second to_json).
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "stamo/latent/torchscript_encoder.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  stamo::TorchScriptSidecar s;
  try {
    s = stamo::TorchScriptSidecar::from_json(text, "fuzz/encoder.pt.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  const std::string once = s.to_json();
  const stamo::TorchScriptSidecar again = stamo::TorchScriptSidecar::from_json(once, "fuzz/round-trip");
  if (again.to_json() != once) std::abort();
  return 0;
}
