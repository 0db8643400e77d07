# singular_tolerance over eps on the paper's arm near the wrist singularity: 66 starts
# (joint 5 at -6 to 6 deg, joint 6 at 11 angles from -170 to 170 deg) x 5 tolerances =
# 330 runs, every start at every eps. The command, 0.5 rad/s about X6 at the rate
# limits, is a rotation about the wrist centre (the paper's hand frame is at it), so
# joints 1-3 stay still; the start joint 6 turns its direction against joint 5's axis,
# as singular_neighbourhood.yaml's direction axis does, and the exact path passes
# delta = asin(|sin theta5 cos theta6|) from theta5 = 0
# (docs/sweeps.md#singular_tolerance-on-three-arms).
name: singular_tolerance on the paper's arm
base:
  name: paper's arm, rotation about the wrist centre
  duration: 6.0
  initial_positions_deg: [0, 30, 60, 0, 0, 0]
  command:
    - {start: 0.0, twist: [0.5, 0, 0, 0, 0, 0]}                 # rad/s about X6; the hand at the wrist centre
  controller:
    rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]                 # rad/s, the paper's
controllers: [coordinated]
axes:
  controller.singular_tolerance_deg: {values: [0, 0.5, 1, 2, 5]}
  initial_positions_deg.4: {values: [-6, -3, -1, 1, 3, 6]}       # start joint 5 (deg): near the singularity
  initial_positions_deg.5: {linspace: [-170, 170, 11]}          # start joint 6 (deg): the command's direction against joint 5's axis
