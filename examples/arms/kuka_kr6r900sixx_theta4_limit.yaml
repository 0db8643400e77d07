# KUKA KR6 R900 sixx, A4 near its +185 deg limit at the wrist singularity.
name: KUKA KR6 R900 sixx joint-4 limit, coordinated
model: package://wristdrake/kuka_kr6r900sixx.urdf
arm: {hand_frame: tool0, tip_offset: [0.0, 0.0, 0.1]}
duration: 5.0
initial_positions_deg: [0, -70, 100, 180, 0, 0]
controller: {limit_aware: true}   # slow the whole command near a joint limit: the tool stops on its path
command:
  - {start: 0.0, twist: [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]}
