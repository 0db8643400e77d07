# KUKA KR6 R900 sixx at its wrist singularity (A5 at 0, elbow bent), commanded to tilt
# the flange about tool0's X axis (KUKA's $FLANGE: Z out of the flange). Joint signs
# differ on this arm (A4 and A6 turn about -X): the coordinated movement turns A4 and
# A6 the same way, which holds the flange still.
name: KUKA KR6 R900 sixx singular tilt, coordinated
model: package://wristdrake/kuka_kr6r900sixx.urdf
arm: {hand_frame: tool0, tip_offset: [0.0, 0.0, 0.1]}   # a 100 mm tool along the flange Z
duration: 5.0
initial_positions_deg: [0, -70, 100, 0, 0, 0]
controller: {limit_aware: true}   # slow the whole command near a joint limit: the tool stops on its path
command:
  - {start: 0.0, twist: [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]}
