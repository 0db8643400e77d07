# ABB IRB 2400 from its wrist singularity: a rotation and a translation of tool0 at once.
name: ABB IRB 2400 combined twist, coordinated
model: package://wristdrake/abb_irb2400.urdf
arm: {hand_frame: tool0, tip_offset: [0.1, 0.0, 0.0]}
duration: 7.0
initial_positions_deg: [0, 20, 10, 0, 0, 0]
controller: {limit_aware: true}   # slow the whole command near a joint limit: the tool stops on its path
command:
  - {start: 0.0, twist: [0.0, 0.3, 0.3, 0.05, 0.0, -0.05]}
