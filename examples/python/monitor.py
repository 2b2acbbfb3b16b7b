#!/usr/bin/env python3
"""A monitor that only observes: subscribers only (connect(observe=True)), so it takes
none of the instance's four target publisher slots; up to 40 may watch at once.
Prints one line per Status (about 10 Hz, and on every change and rejection).

    python/.venv/bin/python examples/python/monitor.py [--instance rtik] [--seconds S]
"""
import argparse
import sys

import rtik


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", default=rtik.DEFAULT_INSTANCE)
    ap.add_argument("--seconds", type=float, default=None, help="stop after this long (default: Ctrl-C)")
    args = ap.parse_args()
    try:
        with rtik.connect(args.instance, observe=True) as c:
            print(f"watching `{c.instance}`: model {c.model.name}, {c.model.joint_count} joints")
            n = 0
            for s in c.status(timeout=args.seconds):
                n += 1
                print(f"#{s.sequence} {s.describe()}; ticks {s.ticks}, overruns {s.overruns}, "
                      f"lateness p99 {s.lateness_interval.p99_ns / 1e3:.1f} us, "
                      f"override {s.speed_override:.2f}", flush=True)
            print(f"{n} status messages")
    except KeyboardInterrupt:
        pass
    except rtik.RtikError as e:
        print(f"monitor.py: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
