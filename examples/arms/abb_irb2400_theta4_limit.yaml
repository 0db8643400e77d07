# ABB IRB 2400, joint 4 near its -200 deg limit at the wrist singularity: the
# counter-rotation must go the way that stays within joint 4's limits.
name: ABB IRB 2400 joint-4 limit, coordinated
model: package://wristdrake/abb_irb2400.urdf
arm: {hand_frame: tool0, tip_offset: [0.1, 0.0, 0.0]}
duration: 5.0
initial_positions_deg: [0, 20, 10, -195, 0, 0]
controller: {limit_aware: true}   # slow the whole command near a joint limit: the tool stops on its path
command:
  - {start: 0.0, twist: [0.0, 0.0, 0.5, 0.0, 0.0, 0.0]}
