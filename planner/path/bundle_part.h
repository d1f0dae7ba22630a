// Internal to stamo_path: what build_bundle_manifold and build_bundle_transitions share.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "stamo/latent/bundle_init.h"
#include "stamo/latent/bundle_update.h"
#include "stamo/latent/latent_state.h"

namespace stamo {

/// The latents of every training episode of `in`'s dataset, encoded with its encoder, episode by
/// episode; `progress(done, total)` after each.
std::vector<std::vector<LatentState>> encode_training_episodes(const TrainingInputs& in,
                                                               const std::function<void(int, int)>& progress);

/// Commits `file` (staged in `up`) as the bundle part `part` with the manifest entry `extra`, under the
/// bundle's lock; nothing is written (std::runtime_error) if the bundle's encoder is no longer
/// `built_for`'s (another command replaced it while the part was built).
void commit_encoder_part(BundleUpdate& up, const std::filesystem::path& dir, const Manifest& built_for,
                         const std::string& part, const StagedFile& file, const std::string& extra);

}  // namespace stamo
