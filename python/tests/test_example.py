"""python/examples/plan.py, run as a user would."""
import os
import subprocess
import sys


def run_example(source_dir, *args):
    return subprocess.run([sys.executable, str(source_dir / "python" / "examples" / "plan.py"), *args],
                          env=dict(os.environ), capture_output=True, text=True, timeout=120)


def test_example_plans_in_process_and_prints_the_actions(source_dir):
    d = source_dir / "examples" / "data"
    p = run_example(source_dir, "--bundle", str(source_dir / "models" / "reach"),
                    str(d / "reach_start.png"), str(d / "reach_goal.png"))
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("status ok, ") and "steps of 3-d actions" in p.stdout


def test_example_refuses_a_missing_image_with_one_line_and_exit_2(source_dir, tmp_path):
    p = run_example(source_dir, "--bundle", str(source_dir / "models" / "reach"),
                    str(tmp_path / "none.png"), str(tmp_path / "none.png"))
    assert p.returncode == 2
    assert p.stderr.startswith("error: read_image: cannot read an image from") and p.stderr.count("\n") == 1
