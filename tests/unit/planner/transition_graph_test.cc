#include "stamo/path/transition_graph.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "test_temp_dir.h"

namespace stamo {
namespace {

LatentState at(float x, float y) {
  MatrixRowF m(1, 2);
  m << x, y;
  return LatentState(m);
}

/// Two recorded motions: along x from (0, 0) to (10, 0), then (another episode) along y from (10, 0)
/// to (10, 10), in unit steps. The straight line from (0, 0) to (10, 10) crosses empty space.
std::vector<std::vector<LatentState>> l_shaped() {
  std::vector<std::vector<LatentState>> eps(2);
  for (int i = 0; i <= 10; ++i) eps[0].push_back(at(static_cast<float>(i), 0));
  for (int i = 0; i <= 10; ++i) eps[1].push_back(at(10, static_cast<float>(i)));
  return eps;
}

Eigen::VectorXf flat(float x, float y) { return at(x, y).flat(); }

TEST(TransitionGraph, ThePathFollowsRecordedStepsRoundTheCornerNotTheStraightLine) {
  const TransitionGraph g = TransitionGraph::build(l_shaped(), {});
  EXPECT_EQ(g.nodes(), 22);
  EXPECT_EQ(g.transition_edges(), 20);
  EXPECT_FLOAT_EQ(g.step_length(), 1.0f);
  const GraphPath p = g.shortest_path(flat(0, 0), flat(10, 10), 1);
  ASSERT_TRUE(p.found) << p.message;
  // Every consecutive pair of the path is a stored edge.
  for (size_t i = 0; i + 1 < p.nodes.size(); ++i) {
    bool edge = false;
    for (const auto& [to, kind] : g.out_edges(p.nodes[i])) edge |= to == p.nodes[i + 1];
    EXPECT_TRUE(edge) << "no edge " << p.nodes[i] << " -> " << p.nodes[i + 1];
  }
  // It goes through the corner (10, 0): no node of it is off the two recorded motions.
  bool corner = false;
  for (int n : p.nodes) {
    const auto z = g.points().row(n);
    corner |= z(0) == 10 && z(1) == 0;
    EXPECT_TRUE(z(1) == 0 || z(0) == 10) << "node " << n << " at (" << z(0) << ", " << z(1) << ")";
  }
  EXPECT_TRUE(corner);
  EXPECT_NEAR(p.cost, 20.0, 1e-5);
}

TEST(TransitionGraph, RecordedStepsAreDirectedWithoutLinks) {
  TransitionGraphOptions o;
  o.link_scale = 0;  // transitions only
  const TransitionGraph g = TransitionGraph::build(l_shaped(), o);
  EXPECT_EQ(g.edges(), g.transition_edges());
  EXPECT_FALSE(g.shortest_path(flat(10, 10), flat(0, 0), 1).found);  // nobody was seen going back
  EXPECT_TRUE(g.shortest_path(flat(0, 0), flat(10, 0), 1).found);
  // The two episodes meet only through a link (both hold (10, 0)): without links, episode 0's end
  // does not lead on.
  EXPECT_FALSE(g.shortest_path(flat(0, 0), flat(10, 10), 1).found);
}

TEST(TransitionGraph, BuildIsDeterministicAndSurvivesSaveAndLoad) {
  const auto dir = test_temp_dir("transition_graph");
  const TransitionGraph a = TransitionGraph::build(l_shaped(), {});
  const TransitionGraph b = TransitionGraph::build(l_shaped(), {});
  EXPECT_EQ(a.hash(), b.hash());
  const auto file = dir / "t.bin";
  a.save(file);
  const TransitionGraph c = TransitionGraph::load(file);
  EXPECT_EQ(c.hash(), a.hash());
  EXPECT_EQ(c.nodes(), a.nodes());
  EXPECT_EQ(c.edges(), a.edges());
  EXPECT_EQ(c.shortest_path(flat(0, 0), flat(10, 10), 2).nodes, a.shortest_path(flat(0, 0), flat(10, 10), 2).nodes);
  EXPECT_EQ(c.episode_of(), a.episode_of());
  EXPECT_EQ(c.frame_of(), a.frame_of());
}

TEST(TransitionGraph, AStrideKeepsEveryNthFrame) {
  TransitionGraphOptions o;
  o.stride = 5;
  const TransitionGraph g = TransitionGraph::build(l_shaped(), o);
  EXPECT_EQ(g.nodes(), 6);  // frames 0, 5, 10 of each episode
  EXPECT_EQ(g.frame_of()[1], 5);
  EXPECT_FLOAT_EQ(g.step_length(), 5.0f);
}

TEST(TransitionGraph, HostileFilesAreRefusedWithAReason) {
  const auto dir = test_temp_dir("bad");
  const TransitionGraph g = TransitionGraph::build(l_shaped(), {});
  const auto good = dir / "good.bin";
  g.save(good);
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto refused = [&](const std::string& content, const std::string& why) {
    const auto f = dir / "bad.bin";
    std::ofstream(f, std::ios::binary | std::ios::trunc) << content;
    try {
      TransitionGraph::load(f);
      ADD_FAILURE() << "loaded: " << why;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  refused(bytes.substr(0, bytes.size() - 4), "header says");
  refused("", "no header line");
  refused(std::string(5000, 'x'), "header line longer");
  std::string huge = bytes;
  const auto pos = huge.find("\"nodes\":22");
  ASSERT_NE(pos, std::string::npos);
  huge.replace(pos, 10, "\"nodes\":9e99");
  refused(huge, "'nodes'");
  std::string bad_edge = bytes;
  // The last edge triple's target: an index past the nodes.
  const int32_t past = 1000;
  bad_edge.replace(bad_edge.size() - 8, 4, reinterpret_cast<const char*>(&past), 4);
  refused(bad_edge, "malformed");
}

TEST(TransitionGraph, BadInputIsRefused) {
  EXPECT_THROW(TransitionGraph::build({{at(0, 0)}}, {}), std::invalid_argument);  // one node
  TransitionGraphOptions o;
  o.stride = 0;
  EXPECT_THROW(TransitionGraph::build(l_shaped(), o), std::invalid_argument);
  o = {};
  o.max_nodes = 10;
  EXPECT_THROW(TransitionGraph::build(l_shaped(), o), std::invalid_argument);
  const TransitionGraph g = TransitionGraph::build(l_shaped(), {});
  EXPECT_THROW(g.shortest_path(Eigen::VectorXf::Zero(3), flat(0, 0)), std::invalid_argument);
  EXPECT_THROW(g.shortest_path(flat(0, 0), flat(1, 0), 0), std::invalid_argument);
}

}  // namespace
}  // namespace stamo
