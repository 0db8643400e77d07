# KUKA KR6 R900 sixx from its wrist singularity: a rotation and a translation at once.
name: KUKA KR6 R900 sixx combined twist, coordinated
model: package://wristdrake/kuka_kr6r900sixx.urdf
arm: {hand_frame: tool0, tip_offset: [0.0, 0.0, 0.1]}
duration: 8.0
initial_positions_deg: [0, -70, 100, 0, 0, 0]
controller: {limit_aware: true}   # slow the whole command near a joint limit: the tool stops on its path
command:
  - {start: 0.0, twist: [0.3, 0.3, 0.0, 0.05, 0.0, 0.05]}
