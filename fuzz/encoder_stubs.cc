// Link seams for fuzz targets that compile latent/bundle.cc without libtorch: the two encoder
// loaders it dispatches to. The JSON code under test never calls them; if it did, the fuzz
// run stops here loudly.
#include <cstdio>
#include <cstdlib>

#include "stamo/latent/stamo_encoder.h"
#include "stamo/latent/torchscript_encoder.h"

namespace stamo {

std::unique_ptr<Encoder> load_stamo_encoder(const std::filesystem::path&) {
  std::fputs("fuzz: load_stamo_encoder called from a JSON-only path\n", stderr);
  std::abort();
}

std::unique_ptr<Encoder> load_torchscript_encoder(const std::filesystem::path&, const std::filesystem::path&) {
  std::fputs("fuzz: load_torchscript_encoder called from a JSON-only path\n", stderr);
  std::abort();
}

}  // namespace stamo
