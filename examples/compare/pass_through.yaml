# Passing through the singularity: from theta5 = 5 deg (theta6 = 0) a rotation about -Y6
# (joint 5's axis) at 0.5 rad/s drives theta5 through 0 at t = 0.175 s and on to its -95 deg limit.
# Exactly feasible for joint 5 alone, but the Jacobian is singular on the way.
name: rotation through theta5 = 0 from theta5 = 5 deg
duration: 8.0                        # s
initial_positions_deg: [0, 30, 60, 0, 5, 0]
command:                             # piecewise-constant hand-frame twist
  - {start: 0.0, twist: [0, -0.5, 0, 0, 0, 0]}   # [wx, wy, wz] rad/s, [vx, vy, vz] m/s
controller:
  method: coordinated                # resolved_rate | coordinated
  dead_band: 1.0e-5                  # eta
  coordination_band_deg: 0.01        # delta5
  rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # rad/s
  period: 0.03125                    # s
  limit_aware: false                 # the paper's hard stop at a joint limit (the default: true)
integrator: ab2                      # ab2 | euler
