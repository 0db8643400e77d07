# ABB IRB 2400 at its wrist singularity (joint 5 at 0, elbow bent), commanded to tilt
# the tool about tool0's Z axis: the basic maneuver's analogue. The coordinated
# movement turns joints 4 and 6 by 90 deg (joint 5's axis onto the command) with the
# tool held still, then joint 5 tilts it. Limits are the model's (published).
name: ABB IRB 2400 singular tilt, coordinated
model: package://wristdrake/abb_irb2400.urdf
arm: {hand_frame: tool0, tip_offset: [0.1, 0.0, 0.0]}   # a 100 mm tool along the flange axis
duration: 5.0
initial_positions_deg: [0, 20, 10, 0, 0, 0]
controller: {limit_aware: true}   # slow the whole command near a joint limit: the tool stops on its path
command:
  - {start: 0.0, twist: [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]}
