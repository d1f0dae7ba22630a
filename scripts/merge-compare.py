#!/usr/bin/env python3
"""Join `stamo compare --json-out` reports of one comparison split into episode ranges.

Usage: scripts/merge-compare.py OUT.json IN1.json IN2.json ...
Each input must come from `stamo compare --first-episode K --episodes N` with the same env, model, seed,
goals, budget, methods and DINO-WM options; the episode ranges must not overlap. The merged report
recomputes every figure (success, plan-call and per-episode p50/p95, steps, distances, speed ratios) from
the per-episode records and prints its Markdown table.
Caveat: StaMo episodes that take an OMPL detour can differ between one long run and the same episodes
split over processes (OMPL's RNG is seeded once per process, so a plan depends on what the process planned
before); DINO-WM episodes are seeded per episode and do not.
"""
import json, os, sys, tempfile

KEYS = ("env", "model", "seed", "goals", "step_budget", "replan_every_chunks", "dinowm_options", "stamo_path",
        "stamo_refiner")
# Reports written before a key existed ran with the default of their day (roadmap and MMA became the
# defaults on 2026-12-16, when the reports started to record them).
DEFAULTS = {"stamo_path": "rrtconnect", "stamo_refiner": "slsqp"}


def percentile(v, q):
    if not v: return 0.0
    v = sorted(v)
    pos = q * (len(v) - 1)
    lo = int(pos); hi = min(len(v) - 1, lo + 1)
    return v[lo] + (pos - lo) * (v[hi] - v[lo])


def main(argv):
    if len(argv) < 3 or argv[1] in ("-h", "--help"):
        print(__doc__.strip()); return 0 if len(argv) > 1 and argv[1] in ("-h", "--help") else 2
    reports = []
    for f in argv[2:]:
        try:
            reports.append(json.load(open(f)))
        except (OSError, ValueError) as e:
            sys.exit(f"merge-compare: error: {f}: {e}")
    first = reports[0]
    for f, r in zip(argv[2:], reports):
        for k in KEYS:
            mine, theirs = r.get(k, DEFAULTS.get(k)), first.get(k, DEFAULTS.get(k))
            if mine != theirs:
                sys.exit(f"merge-compare: error: {f}: {k} is {mine!r}, the first report has {theirs!r}")
        if set(r["methods"]) != set(first["methods"]):
            sys.exit(f"merge-compare: error: {f}: methods {sorted(r['methods'])} differ from {sorted(first['methods'])}")
        for m, s in r["methods"].items():
            if "per_episode" not in s:
                sys.exit(f"merge-compare: error: {f}: no per-episode records (written by a newer stamo compare)")
    seen = {}
    for f, r in zip(argv[2:], reports):
        for e in range(r.get("first_episode", 0), r.get("first_episode", 0) + r["episodes"]):
            if e in seen: sys.exit(f"merge-compare: error: episode {e} is in both {seen[e]} and {f}")
            seen[e] = f
    out = {k: first.get(k, DEFAULTS.get(k)) for k in KEYS}
    out["episodes"] = len(seen)
    out["episode_indices"] = sorted(seen)
    out["merged_from"] = argv[2:]
    out["predictor"] = first.get("predictor", {})
    out["methods"] = {}
    lines = [f"### stamo compare --env {first['env']} ({len(seen)} episodes merged from {len(reports)} runs, "
             f"seed {first['seed']}, goals {first['goals']}, budget {first['step_budget']} steps"
             + (f", StaMo path {first['stamo_path']}" if first.get("stamo_path") else "")
             + (f", refiner {first['stamo_refiner']}" if first.get("stamo_refiner") else "") + ")", "",
             "| method | success | plan call p50 / p95 (ms) | planning per episode p50 / p95 (ms) | env steps (mean) | "
             "plans / episode | final goal distance (mean) |", "|---|---|---|---|---|---|---|"]
    p50 = {}
    for m in first["methods"]:
        eps = sorted((e for r in reports for e in r["methods"][m]["per_episode"]), key=lambda e: e["episode"])
        calls = [c for e in eps for c in e["call_ms"]]
        per_ep = [e["plan_ms"] for e in eps]
        n = len(eps); succ = sum(1 for e in eps if e["success"])
        s = {"success_rate": succ / n if n else 0, "successes": succ, "episodes": n,
             "plan_call_ms_p50": percentile(calls, .5), "plan_call_ms_p95": percentile(calls, .95),
             "episode_plan_ms_p50": percentile(per_ep, .5), "episode_plan_ms_p95": percentile(per_ep, .95),
             "env_steps_mean": sum(e["steps"] for e in eps) / max(1, n), "plans": len(calls),
             "final_distance_mean": sum(e["final_distance"] for e in eps) / max(1, n), "per_episode": eps}
        out["methods"][m] = s
        p50[m] = s["plan_call_ms_p50"]
        lines.append(f"| {m} | {succ}/{n} ({100 * s['success_rate']:.0f}%) | {s['plan_call_ms_p50']:.3g} / "
                     f"{s['plan_call_ms_p95']:.3g} | {s['episode_plan_ms_p50']:.3g} / {s['episode_plan_ms_p95']:.3g} | "
                     f"{s['env_steps_mean']:.1f} | {len(calls) / max(1, n):.1f} | {s['final_distance_mean']:.4f} |")
    ratio = lambda slow, fast: p50[slow] / p50[fast] if slow in p50 and fast in p50 and p50[fast] > 0 else 0
    out["speed_ratio_open_p50"] = ratio("dinowm-open", "stamo-open")
    out["speed_ratio_mpc_p50"] = ratio("dinowm-mpc", "stamo-mpc")
    lines += ["", f"DINO-WM plan call / StaMo plan call (p50 over the merged calls): open "
              f"{out['speed_ratio_open_p50']:.0f}x, MPC {out['speed_ratio_mpc_p50']:.0f}x (0: not run)"]
    out["markdown"] = "\n".join(lines) + "\n"
    d = os.path.dirname(os.path.abspath(argv[1]))
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".merge-compare.")
    with os.fdopen(fd, "w") as f: json.dump(out, f, indent=2); f.write("\n")
    os.replace(tmp, argv[1])
    print(out["markdown"], end="")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
