#!/usr/bin/python3
"""Plan with the stamo Python module (docs/python.md).

In process, from a model bundle:
    python3 plan.py --bundle models/reach examples/data/reach_start.png examples/data/reach_goal.png
Through a running service (`stamo serve --models models`):
    python3 plan.py --model reach --domain 0 examples/data/reach_start.png examples/data/reach_goal.png
"""
import argparse
import sys

import numpy as np

import stamo


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("start", help="start image (PNG/JPEG)")
    ap.add_argument("goal", help="goal image (PNG/JPEG)")
    where = ap.add_mutually_exclusive_group(required=True)
    where.add_argument("--bundle", help="plan in process with this bundle directory")
    where.add_argument("--model", help="plan with this model of a running `stamo serve`")
    ap.add_argument("--domain", type=int, default=-1, help="DDS domain id (default: CYCLONEDDS_URI's)")
    ap.add_argument("--timeout-ms", type=float, default=10000, help="reply timeout of the service client")
    ap.add_argument("--deadline-ms", type=float, default=0, help="planning deadline (0: none)")
    args = ap.parse_args()

    try:
        start, goal = stamo.read_image(args.start), stamo.read_image(args.goal)
        if args.bundle:
            result = stamo.Planner(args.bundle).plan(start, goal, deadline_ms=args.deadline_ms)
            status, message = result.status, result.message
        else:
            client = stamo.PlanClient(domain=args.domain, timeout_ms=args.timeout_ms)
            reply = client.plan(args.model, start, goal, deadline_ms=args.deadline_ms)
            result, status, message = reply.result, reply.status, reply.message
    except (ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if status != "ok":
        print(f"{status}: {message}", file=sys.stderr)
        return 1
    np.set_printoptions(precision=3, suppress=True)
    print(f"status {status}, {result.actions.shape[0]} steps of {result.actions.shape[1]}-d actions "
          f"(chunk {result.chunk}), confidence {result.confidence:.3f}, "
          f"{result.waypoints.shape[0]} waypoints, total {result.timings['total_ms']:.1f} ms")
    print(result.actions)
    return 0


if __name__ == "__main__":
    sys.exit(main())
