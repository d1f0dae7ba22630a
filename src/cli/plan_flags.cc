#include "plan_flags.h"

namespace stamo::cli {

void add_plan_flags(CLI::App* c, PlanFlags& f) {
  c->add_flag("--no-refine", f.no_refine, "Skip the NLopt refinement");
  c->add_option("--head", f.head, "Action head: linear or mlp (default: the bundle's)")
      ->check(CLI::IsMember({"linear", "mlp"}));
  c->add_option("--path", f.path, "Latent path planner: roadmap (default), rrtconnect, prm, bitstar or none")
      ->check(CLI::IsMember(path_planner_names()));
  c->add_option("--search", f.search,
                "After the head: none, or cem through the bundle's latent dynamics (default: the bundle's)")
      ->check(CLI::IsMember({"none", "cem"}));
  c->add_option("--search-seed", f.search_seed,
                "cem: start from the head's actions along the latent line or along the bundle's transition graph "
                "(default: the bundle's)")
      ->check(CLI::IsMember({"line", "graph"}));
}

void apply_plan_flags(const PlanFlags& f, PlanOptions& o) {
  o.refine = !f.no_refine;
  o.head = f.head;
  o.path_planner = parse_path_planner(f.path);
  if (!f.search.empty()) o.search = parse_plan_search(f.search);
  if (!f.search_seed.empty()) o.search_seed = parse_search_seed(f.search_seed);
}

}  // namespace stamo::cli
