"""sim_report: the statistics of rtik_sim's report and its text form (the dict
is Sim.report's; rtik_sim.main writes the same dict as JSON for --json-out;
docs/sim.md, "What it reports")."""

import sys

import numpy as np


def percentiles(values):
    if len(values) == 0:
        return {"p50_ns": None, "p99_ns": None, "max_ns": None}
    a = np.asarray(values)
    return {"p50_ns": int(np.percentile(a, 50)), "p99_ns": int(np.percentile(a, 99)),
            "max_ns": int(a.max())}


def print_report(rep, out=sys.stdout):
    def us(v):
        return "-" if v is None else f"{v / 1000:.1f} us"
    lat, cost = rep["lateness"], rep["step_cost"]
    p = lambda *a: print(*a, file=out)  # noqa: E731
    p(f"rtik_sim report: {rep['model']} on instance {rep['instance']}")
    p(f"  steps                {rep['steps']} ({rep['simulated_s']:.3f} s simulated), "
      f"{rep['wakeups']} wake-ups, {rep['missed_deadlines']} deadlines caught up late")
    sch = rep.get("scheduling")
    if sch:
        wake = rep.get("wake", "sleep")
        if wake == "spin":
            wake = f"spin (polling the last {rep['spin_us']:g} us)"
        p(f"  scheduling           {sch['policy']} priority {sch['priority']}, wake-up by {wake}")
    p(f"  wake-up lateness     p50 {us(lat['p50_ns'])}  p99 {us(lat['p99_ns'])}  max {us(lat['max_ns'])}")
    p(f"  step cost            p50 {us(cost['p50_ns'])}  p99 {us(cost['p99_ns'])}  max {us(cost['max_ns'])}")
    p(f"  commands received    {rep['commands_received']} (ignored {rep['commands_ignored']}, refused as discontinuous {rep['commands_refused']}), "
      f"last state {rep['last_command_state']}")
    p(f"  states published     {rep['states_published']} (dropped {rep['states_dropped']}, "
      f"pending at exit {rep['states_pending_at_exit']})")
    sat = ", ".join(f"{k} {v}" for k, v in rep["saturated_steps"].items())
    p(f"  torque saturation    steps per joint: {sat}")
    t = rep["tracking_error_rad"]
    if t:
        p(f"  tracking |q - q_cmd| p50 {t['p50']:.2e}  p99 {t['p99']:.2e}  max {t['max']:.2e}  "
          f"last {t['last']:.2e} rad (max over joints, each step after the first command)")
