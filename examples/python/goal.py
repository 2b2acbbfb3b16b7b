#!/usr/bin/env python3
"""A goal and wait: connect, send one tip goal, wait until it converged.

Start a controller first (`./target/release/rtik-controller run`), then, in the
package's environment (python/setup.sh):

    python/.venv/bin/python examples/python/goal.py [--instance rtik] [--xyz X Y Z]

Without --xyz the goal is the tip's position now, moved 10% of the way toward the
base's origin (reachable on any arm that is not folded onto its base)."""
import argparse
import sys

import rtik


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", default=rtik.DEFAULT_INSTANCE)
    ap.add_argument("--xyz", type=float, nargs=3, metavar=("X", "Y", "Z"))
    ap.add_argument("--timeout", type=float, default=60.0, help="hang guard, s")
    args = ap.parse_args()
    try:
        with rtik.connect(args.instance) as c:
            m = c.model
            print(f"controller on `{c.instance}`: model {m.name}, {m.joint_count} joints "
                  f"({', '.join(m.joint_names)}), state {c.state}")
            tip = list(c.last_command.tip)
            goal = args.xyz or [0.9 * x for x in tip]
            seq = c.goal(goal)
            print(f"target {seq}: go from {fmt(tip)} to {fmt(goal)}")
            cmd = c.wait_converged(seq, timeout=args.timeout)
            print(f"converged at {fmt(cmd.tip)}, position error {cmd.position_error:.1e}")
    except rtik.RtikError as e:
        print(f"goal.py: {e}", file=sys.stderr)
        return 1
    return 0


def fmt(v):
    return "(" + ", ".join(f"{x:.3f}" for x in v) + ")"


if __name__ == "__main__":
    sys.exit(main())
