// validate() of the options structs filled from flags, recipes and manifests: the defaults pass, a
// bad value is refused naming the field and the value, and the function that uses the options
// refuses them the same way.
#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>
#include <string>

#include "stamo/models/features.h"
#include "stamo/models/latent_dynamics.h"
#include "stamo/path/manifold.h"
#include "stamo/models/mlp_head.h"
#include "stamo/optimize/refiner.h"
#include "stamo/models/ridge.h"
#include "stamo/path/roadmap.h"
#include "stamo/models/tuples.h"

namespace stamo {
namespace {

/// The message of `o.validate()`, or "" if it passed.
template <class Options>
std::string refusal(const Options& o) {
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

/// Whether `message` names every one of `words`.
::testing::AssertionResult names(const std::string& message, std::initializer_list<const char*> words) {
  if (message.empty()) return ::testing::AssertionFailure() << "accepted";
  for (const char* w : words)
    if (message.find(w) == std::string::npos) return ::testing::AssertionFailure() << "'" << w << "' not in: " << message;
  return ::testing::AssertionSuccess();
}

TEST(RefinerOptions, DefaultsPassAndABadValueIsRefusedNamingTheField) {
  EXPECT_EQ(refusal(RefinerOptions{}), "");
  RefinerOptions o;
  o.w_smooth = -0.5;
  EXPECT_TRUE(names(refusal(o), {"RefinerOptions", "w_smooth", "-0.5"}));
  o = {};
  o.max_eval = 0;
  EXPECT_TRUE(names(refusal(o), {"max_eval", "0"}));
  o = {};
  o.ftol_rel = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(names(refusal(o), {"ftol_rel", "nan"}));
  o = {};
  o.algorithm = RefinerAlgorithm::kLbfgs;
  o.max_step_norm = 0.1;
  EXPECT_TRUE(names(refusal(o), {"lbfgs", "max_step_norm"}));
}

TEST(RoadmapOptions, DefaultsPassAndABadValueIsRefusedNamingTheField) {
  EXPECT_EQ(refusal(RoadmapOptions{}), "");
  RoadmapOptions o;
  o.neighbours = 0;
  EXPECT_TRUE(names(refusal(o), {"RoadmapOptions", "neighbours", "0"}));
  o = {};
  o.resolution = -1;
  EXPECT_TRUE(names(refusal(o), {"resolution", "-1"}));
}

TEST(TupleOptions, DefaultsPassAndABadValueIsRefusedNamingTheFieldAlsoByMakeTuples) {
  EXPECT_EQ(refusal(TupleOptions{}), "");
  TupleOptions o;
  o.stride = 0;
  EXPECT_TRUE(names(refusal(o), {"TupleOptions", "stride", "0"}));
  try {
    (void)make_tuples({}, o);
    ADD_FAILURE() << "make_tuples accepted stride 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(names(e.what(), {"stride"}));
  }
  o = {};
  o.horizon = 0;
  EXPECT_TRUE(names(refusal(o), {"horizon", "0"}));
  o = {};
  o.max_tuples = -3;
  EXPECT_TRUE(names(refusal(o), {"max_tuples", "-3"}));
}

TEST(MlpOptions, DefaultsPassAndABadValueIsRefusedNamingTheField) {
  EXPECT_EQ(refusal(MlpOptions{}), "");
  MlpOptions o;
  o.activation = static_cast<MlpActivation>(7);  // names are refused where they are read: parse_mlp_activation
  EXPECT_TRUE(names(refusal(o), {"MlpOptions", "activation", "7"}));
  std::string parsed;
  try {
    (void)parse_mlp_activation("tanh");
  } catch (const std::invalid_argument& e) {
    parsed = e.what();
  }
  EXPECT_TRUE(names(parsed, {"activation", "'tanh'", "gelu, relu"}));
  EXPECT_EQ(parse_mlp_activation(to_string(MlpActivation::kRelu)), MlpActivation::kRelu);
  o = {};
  o.learning_rate = 0;
  EXPECT_TRUE(names(refusal(o), {"learning_rate", "0"}));
  o = {};
  o.patience = 0;
  EXPECT_TRUE(names(refusal(o), {"patience"}));
  o = {};
  o.layers = 1000;
  EXPECT_TRUE(names(refusal(o), {"layers", "1000"}));
}

TEST(RidgeOptions, DefaultsPassAndABadValueIsRefusedNamingTheField) {
  EXPECT_EQ(refusal(RidgeOptions{}), "");
  RidgeOptions o;
  o.lambdas = {1e-3, -1, 1};
  EXPECT_TRUE(names(refusal(o), {"RidgeOptions", "lambdas[1]", "-1"}));
  o.lambdas.clear();
  EXPECT_TRUE(names(refusal(o), {"lambdas", "empty"}));
}

TEST(FeatureOptions, DefaultsPassAndABadValueIsRefusedNamingTheField) {
  EXPECT_EQ(refusal(FeatureOptions{}), "");
  FeatureOptions o;
  o.dense_grid = 0;
  EXPECT_TRUE(names(refusal(o), {"FeatureOptions", "dense_grid", "0"}));
  o = {};
  o.pixel_grid = 100000;
  EXPECT_TRUE(names(refusal(o), {"pixel_grid", "100000"}));
}

TEST(ManifoldOptions, DefaultsPassAndABadValueIsRefusedNamingTheField) {
  EXPECT_EQ(refusal(ManifoldOptions{}), "");
  ManifoldOptions o;
  o.quantile = 1.5;
  EXPECT_TRUE(names(refusal(o), {"ManifoldOptions", "quantile", "1.5"}));
  o = {};
  o.radius_scale = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(names(refusal(o), {"radius_scale", "inf"}));
  o = {};
  o.k = 0;
  EXPECT_TRUE(names(refusal(o), {"k must be >= 1", "0"}));
  // LatentManifold::build refuses them the same way, before touching the latents.
  std::mt19937_64 rng(0);
  try {
    LatentManifold::build({}, o, rng);
    ADD_FAILURE() << "k = 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(names(e.what(), {"ManifoldOptions", "k must be >= 1"}));
  }
}

TEST(PredictorTrainOptions, DefaultsPassAndABadValueIsRefusedNamingTheField) {
  EXPECT_EQ(refusal(PredictorTrainOptions{}), "");
  PredictorTrainOptions o;
  o.lr = 0;
  EXPECT_TRUE(names(refusal(o), {"PredictorTrainOptions", "lr", "0"}));
  o = {};
  o.batch = -3;
  EXPECT_TRUE(names(refusal(o), {"batch", "-3"}));
  o = {};
  o.weight_decay = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(names(refusal(o), {"weight_decay", "nan"}));
}

}  // namespace
}  // namespace stamo
