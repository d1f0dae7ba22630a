#pragma once
// Test fixtures: TorchScript encoders built in C++ (torch::jit::Module::define)
// and saved with Module::save, the same archive format torch.jit.save writes.

#include <torch/script.h>

#include <filesystem>
#include <string>

namespace stamo::test {

/// A module whose forward maps x [1,3,H,W] to the per-channel spatial mean
/// times w [3, T*D], viewed as [1,T,D]; dense_features returns the pixels as
/// [1, H*W, 3]. Any input size works. w[c][j] = 0.01 * (j + 1) * (c + 1).
inline void save_mean_encoder(const std::filesystem::path& file, int tokens, int dim,
                              bool with_dense = true) {
  torch::jit::Module m("MeanEncoder");
  auto w = torch::empty({3, tokens * dim});
  for (int c = 0; c < 3; ++c)
    for (int j = 0; j < tokens * dim; ++j) w[c][j] = 0.01f * (j + 1) * (c + 1);
  m.register_parameter("w", w, false);
  m.define("def forward(self, x):\n"
           "    m = x.mean(dim=[2, 3])\n"
           "    return torch.matmul(m, self.w).view(1, " + std::to_string(tokens) + ", " +
           std::to_string(dim) + ")\n");
  if (with_dense)
    m.define("def dense_features(self, x):\n"
             "    return x.flatten(2).transpose(1, 2)\n");
  m.save(file.string());
}

/// A module that only accepts [1,3,size,size] (a flattening matmul), giving
/// [1,tokens,dim].
inline void save_fixed_size_encoder(const std::filesystem::path& file, int size, int tokens,
                                    int dim) {
  torch::jit::Module m("FixedEncoder");
  m.register_parameter("w", torch::full({3 * size * size, tokens * dim}, 0.001f), false);
  m.define("def forward(self, x):\n"
           "    return torch.matmul(x.reshape(1, " + std::to_string(3 * size * size) +
           "), self.w).view(1, " + std::to_string(tokens) + ", " + std::to_string(dim) + ")\n");
  m.save(file.string());
}

}  // namespace stamo::test
