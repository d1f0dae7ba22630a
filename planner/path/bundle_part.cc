#include "bundle_part.h"

#include <stdexcept>

#include "stamo/data/dataset.h"
#include "stamo/latent/bundle.h"

namespace stamo {

std::vector<std::vector<LatentState>> encode_training_episodes(const TrainingInputs& in,
                                                               const std::function<void(int, int)>& progress) {
  const auto& train = in.dataset->train_indices();
  std::vector<std::vector<LatentState>> episodes;
  for (size_t i = 0; i < train.size(); ++i) {
    episodes.push_back(in.encoder->encode_batch(in.dataset->episode(train[i]).images));
    if (progress) progress(static_cast<int>(i + 1), static_cast<int>(train.size()));
  }
  return episodes;
}

void commit_encoder_part(BundleUpdate& up, const std::filesystem::path& dir, const Manifest& built_for,
                         const std::string& part, const StagedFile& file, const std::string& extra) {
  up.commit([&](Manifest& cur) {  // re-read under the bundle's lock
    if (cur.encoder.id != built_for.encoder.id)
      throw std::runtime_error("the encoder of bundle '" + dir.string() + "' changed while building (" +
                               built_for.encoder.id + " -> " + cur.encoder.id + "); nothing written");
    add_part(dir, cur, part, file.name, extra);
  });
}

}  // namespace stamo
