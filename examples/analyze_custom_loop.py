"""The error analysis on a log that wristdrake's simulation did not write.

Here the "run" is a plain Python loop (your own controller, a hardware log, ...):
the paper's step function drives the arm through a command of our choosing (a tilt
about X6 + Y6 from the wrist singularity), with Euler integration and hard stops.
The coordinated movement first turns joints 4 and 6 by 45 deg (0.785 rad at 0.5
rad/s: a lag of 1.57 s); the resolved-rate equations oscillate instead. analysis.analyze_run needs
only arrays: times, joint angles, the commanded joint rates and the twist schedule.

    python examples/analyze_custom_loop.py
"""

import math

import numpy as np

from wristdrake.analysis import metrics as analysis
from wristdrake.control import resolved_rate as rr
from wristdrake.control.config import ControllerConfig

DEG = math.pi / 180.0
h = 1.0 / 32.0
segments = [(0.0, [0.3, 0.3, 0.0, 0.0, 0.0, 0.0])]  # tilt about X6 + Y6, rad/s
duration = 5.0

for method in ("resolved_rate", "coordinated"):
    p = ControllerConfig(method=method, integrator="euler")  # the paper's parameters
    q = np.zeros(6)
    memory = rr.StepMemory()
    t_log, q_log, v_log = [], [], []
    for k in range(int(round(duration / h)) + 1):
        t = k * h
        twist = next(tw for start, tw in reversed(segments) if t >= start - 1e-12)
        out = rr.solve_step(q, np.array(twist), p, memory)
        memory = out.memory
        t_log.append(t)
        q_log.append(q.copy())
        v_log.append(out.rates)
        q = np.clip(q + h * out.rates, p.position_lower, p.position_upper)  # Euler, hard stops

    m = analysis.analyze_run(
        t=t_log,
        q=q_log,
        v=v_log,
        segments=segments,
        rate_limits=p.rate_limits,
        lower=p.position_lower,
        upper=p.position_upper,
        period=h,
        duration=duration,
    )
    osc_text = "none" if m.oscillation is None else f"at {m.oscillation.start_s:.2f} s"
    print(
        f"{method:>13}: lag {m.lag_s:.3f} s, path deviation "
        f"{m.path_deviation_m * 1000:.3f} mm, orientation error "
        f"{m.orientation_error_deg:.3f} deg, rate reversals {list(m.rate_reversals)}, "
        f"oscillation {osc_text}, "
        f"completed {m.completed} (reached {100 * m.progress:.0f} % of the ideal "
        f"motion: rate control does not make up the lag)"
    )
