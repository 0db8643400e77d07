# singular_tolerance on the paper's arm: 9 near-singular starts x 4 tolerances = 36 runs
# (docs/controller.md#singular_tolerance-cutting-through-the-wrist-singularity).
# Each start tilts the wrist theta5 = 3, 6 or 9 deg (theta6 = 0) and commands 0.5 rad/s
# about an axis 1, 5 or 10 deg off -Y6, so the hand turns toward theta5 = 0 and its
# exact path passes delta = asin(sin theta5 sin(offset)) = 0.05 to 1.6 deg from it.
name: singular_tolerance on aimed near-singular starts
base:
  name: aimed near-singular start
  duration: 6.0
  initial_positions_deg: [0, 30, 60, 0, 6, 0]
  command:
    - {start: 0.0, twist: [0, -0.5, 0, 0, 0, 0]}      # turned by command.0.direction_deg
  controller:
    rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]       # rad/s, the paper's
    limit_aware: true
controllers: [coordinated]
axes:
  controller.singular_tolerance_deg: {values: [0, 0.5, 1, 2]}
  command.0.direction_deg: {values: [-89, -85, -80]}  # from X6 toward Y6: 1, 5, 10 deg off -Y6
  initial_positions_deg.4: {values: [3, 6, 9]}         # start theta5 (deg)
