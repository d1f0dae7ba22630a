#!/usr/bin/env python3
"""The README's table of the issue's 50-episode comparison, from the merged reports in a directory.

Usage: scripts/compare50-table.py [DIR]   (DIR defaults to results/compare50)
For each built-in environment it reads DIR/<env>.json (all 50 episodes merged) or else the largest
DIR/<env>.first<N>.json (the episodes done so far, from episode 0), and prints one Markdown row: successes
of the four methods, whether StaMo MPC's success is at least DINO-WM MPC's (and at least double on
push_cube, the paper's claim), the plan-call p50 of each method and the DINO-WM / StaMo plan-call ratios
(p50, open loop and MPC; goal >= 1000x). Every figure is read from the reports, nothing is typed in.
"""
import glob, json, os, re, sys

ENVS = ("reach", "point_maze", "wall", "push_cube")
METHODS = ("stamo-open", "stamo-mpc", "dinowm-open", "dinowm-mpc")


def report(d, env):
    full = os.path.join(d, env + ".json")
    if os.path.exists(full):
        return full
    firsts = []
    for f in glob.glob(os.path.join(d, env + ".first*.json")):
        m = re.fullmatch(re.escape(env) + r"\.first(\d+)\.json", os.path.basename(f))
        if m:
            firsts.append((int(m.group(1)), f))
    return max(firsts)[1] if firsts else None


def ms(v):
    return f"{v / 1000:.1f} s" if v >= 1000 else f"{v:.1f} ms"


def main(argv):
    if len(argv) > 1 and argv[1] in ("-h", "--help"):
        print(__doc__.strip()); return 0
    d = argv[1] if len(argv) > 1 else "results/compare50"
    if not os.path.isdir(d):
        sys.exit(f"compare50-table: error: {d} is not a directory")
    print("| env (episodes) | StaMo open | StaMo MPC | DINO-WM open | DINO-WM MPC | goal: StaMo MPC >= DINO-WM MPC "
          "| plan call p50: StaMo open / MPC, DINO-WM open / MPC | ratio open / MPC (goal >= 1000x) | report |")
    print("|---|---|---|---|---|---|---|---|---|")
    for env in ENVS:
        f = report(d, env)
        if f is None:
            print(f"| {env} | not run | | | | | | | |"); continue
        try:
            j = json.load(open(f))
            m = {k: j["methods"][k] for k in METHODS}
        except (OSError, ValueError, KeyError) as e:
            sys.exit(f"compare50-table: error: {f}: {e}")
        s = {k: f"{v['successes']}/{v['episodes']}" for k, v in m.items()}
        a, b = m["stamo-mpc"]["successes"], m["dinowm-mpc"]["successes"]
        goal = ("met" if a >= b else "missed") + f" ({a} vs {b})"
        if env == "push_cube":
            goal += "; double: " + ("met" if b == 0 and a > 0 or b > 0 and a >= 2 * b else "not shown")
        calls = " / ".join(ms(m[k]["plan_call_ms_p50"]) for k in METHODS)
        ro, rm = j["speed_ratio_open_p50"], j["speed_ratio_mpc_p50"]
        print(f"| {env} ({j['episodes']}) | {s['stamo-open']} | **{s['stamo-mpc']}** | {s['dinowm-open']} | "
              f"{s['dinowm-mpc']} | {goal} | {calls} | {ro:.0f}x / {rm:.0f}x | `{os.path.basename(f)}` |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
