#!/usr/bin/env python3
"""Set a bundle's planner configuration (the manifest's top-level "planner" object).

Usage: scripts/set-planner-config.py models/wall '{"refiner": {"w_goal": 0}}'
Merges the given JSON object into manifest.json's "planner" key (written atomically).
"""
import json, os, sys, tempfile

if len(sys.argv) != 3 or sys.argv[1] in ("-h", "--help"):
    print(__doc__.strip()); sys.exit(0 if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help") else 2)
path = os.path.join(sys.argv[1], "manifest.json")
try:
    m = json.load(open(path))
    patch = json.loads(sys.argv[2])
except (OSError, ValueError) as e:
    sys.exit(f"set-planner-config: error: {e}")
if not isinstance(patch, dict):
    sys.exit("set-planner-config: error: the configuration must be a JSON object")
cfg = m.setdefault("planner", {})
for k, v in patch.items():
    if isinstance(v, dict) and isinstance(cfg.get(k), dict): cfg[k].update(v)
    else: cfg[k] = v
fd, tmp = tempfile.mkstemp(dir=sys.argv[1], prefix=".manifest.")
with os.fdopen(fd, "w") as f: json.dump(m, f, indent=2); f.write("\n")
os.replace(tmp, path)
print(f"{path}: planner = {json.dumps(cfg)}")
