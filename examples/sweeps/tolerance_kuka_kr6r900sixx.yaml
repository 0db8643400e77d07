# singular_tolerance over eps on the KUKA KR6 R900 sixx near its wrist singularity, the
# hand frame the flange (tool0, KUKA's $FLANGE: Z out of the flange, 80 mm from the
# wrist centre): 66 starts x 5 tolerances = 330 runs. The command turns the flange at
# 0.5 rad/s about its X axis *about the wrist centre*: a twist of tool0 whose linear part
# is the flange's velocity under that rotation, v = w x (p_flange - p_wrist) =
# [0.5, 0, 0] x [0, 0, 0.08] = [0, -0.04, 0] m/s, so joints 1-3 stay still. Joints at
# the paper's 0.5 rad/s, the model's position limits
# (docs/sweeps.md#singular_tolerance-on-three-arms).
name: singular_tolerance on the KUKA KR6 R900 sixx, flange frame
base:
  name: KUKA KR6 R900 sixx, rotation about the wrist centre
  model: package://wristdrake/kuka_kr6r900sixx.urdf
  arm: {hand_frame: tool0}
  duration: 6.0
  initial_positions_deg: [0, -70, 100, 0, 0, 0]
  command:
    - {start: 0.0, twist: [0.5, 0, 0, 0, -0.04, 0]}             # about tool0's X, through the wrist centre
  controller:
    rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]                 # rad/s, the paper's
controllers: [coordinated]
axes:
  controller.singular_tolerance_deg: {values: [0, 0.5, 1, 2, 5]}
  initial_positions_deg.4: {values: [-6, -3, -1, 1, 3, 6]}       # start joint 5 (deg): near the singularity
  initial_positions_deg.5: {linspace: [-170, 170, 11]}          # start joint 6 (deg): the command's direction against joint 5's axis
