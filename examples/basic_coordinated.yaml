# The paper's basic test maneuver (figs. 5 and 7): start at the wrist singularity
# (all joints zero), command a rotation about X6 at 0.5 rad/s, coordinated wrist
# movement on. Joints 4 and 6 counter-rotate 90 deg (pi/2 / 0.5 = 3.14 s, hand
# still), then joint 5 tilts the hand to its 95 deg limit.
name: basic maneuver, coordinated
duration: 8.0                        # s
initial_positions_deg: [0, 0, 0, 0, 0, 0]
command:                             # piecewise-constant hand-frame twist
  - {start: 0.0, twist: [0.5, 0, 0, 0, 0, 0]}   # [wx, wy, wz] rad/s, [vx, vy, vz] m/s
controller:
  method: coordinated                # resolved_rate | coordinated
  dead_band: 1.0e-5                  # eta
  coordination_band_deg: 0.01        # delta5
  rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]   # rad/s
  period: 0.03125                    # s
  limit_aware: false                 # the paper's hard stop at a joint limit (the default: true)
integrator: ab2                      # ab2 | euler
