#!/usr/bin/env python3
"""A streamed twist: move the tip at a constant velocity for a while, sending one twist
sample every 10 ms, then stop sending: the controller ramps the arm to rest within the
limits when the stream's timeout passes (state `holding`).

Start a controller from a posture that is not singular, e.g.
`./target/release/rtik-controller run --start ready`, then

    python/.venv/bin/python examples/python/twist_stream.py [--instance rtik] [--v VX VY VZ] [--seconds S]
"""
import argparse
import math
import sys
import time

import rtik


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", default=rtik.DEFAULT_INSTANCE)
    ap.add_argument("--v", type=float, nargs=3, default=[0.0, 0.0, -2.0],
                    metavar=("VX", "VY", "VZ"), help="tip velocity, length units/s (base frame)")
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--timeout", type=float, default=60.0, help="hang guard, s")
    args = ap.parse_args()
    try:
        with rtik.connect(args.instance) as c:
            start = list(c.last_command.tip)
            t_end = time.monotonic() + args.seconds
            samples, slowed = 0, set()
            while time.monotonic() < t_end:
                seq = c.twist(args.v, timeout_s=0.1)
                samples += 1
                next_at = time.monotonic() + 0.01
                while time.monotonic() < next_at:
                    slowed.update(rtik.Slowing(x.slowing) for x in c.poll()[0])
                    time.sleep(0.001)
            held = c.wait_for(rtik.State.HOLDING, seq, timeout=args.timeout)
            moved = [b - a for a, b in zip(start, held.tip)]
            print(f"{samples} twist samples of {args.v} in {args.seconds:g} s; the stream "
                  f"stopped and the arm holds")
            print(f"tip moved {math.sqrt(sum(m * m for m in moved)):.3f} units: "
                  f"({', '.join(f'{m:.3f}' for m in moved)})")
            print(f"slowing seen: {', '.join(sorted(str(s) for s in slowed))}")
            # The Status of the change goes out in the same tick as the command, and
            # may not have been read yet.
            st = c.last_status
            if st.state != rtik.State.HOLDING:
                st = next((s for s in c.status(timeout=args.timeout)
                           if s.state == rtik.State.HOLDING), st)
            print(f"status: {st.describe()}; stream timeouts {st.stream_timeouts}")
    except rtik.RtikError as e:
        print(f"twist_stream.py: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
