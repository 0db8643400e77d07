# The singular neighbourhood of the paper's arm, every controller: 1,667 random samples
# x 6 controllers = 10,002 runs. Each sample starts the arm near the wrist singularity
# (joint 5 within 10 deg of 0, joint 6 anywhere) and commands a 0.5 rad/s rotation in the
# hand's X6-Y6 plane in a random direction: the rotation the paper's coordinated movement
# is built for (at theta5 = 0 only the component along joint 5's axis can start at once).
name: singular neighbourhood of the paper's arm
base:
  name: singular neighbourhood
  duration: 6.0                                       # s: a 90 deg counter-rotation (3.1 s) and the motion after it
  initial_positions_deg: [0, 30, 60, 0, 0, 0]
  command:
    - {start: 0.0, twist: [0.5, 0, 0, 0, 0, 0]}       # turned by command.0.direction_deg
  controller:
    rate_limits: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]       # rad/s, the paper's
controllers: [coordinated, resolved_rate, drake_diffik, dls, pinv, servo]
samples: 1667
seed: 1
axes:
  initial_positions_deg.5: {uniform: [-180, 180]}     # start theta6 (deg)
  command.0.direction_deg: {uniform: [-180, 180]}     # rotation direction from X6 toward Y6 (deg)
  initial_positions_deg.4: {uniform: [-10, 10]}       # start theta5 (deg): the singular neighbourhood
