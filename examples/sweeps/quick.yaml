# Quick start: the paper's arm at the exact wrist singularity (theta5 = 0), a rotation
# of 0.5 rad/s in the hand's X-Y plane. 5 start angles of joint 6 x 5 command directions
# (from X6 toward Y6) = 25 samples, each run by our coordinated movement and by Drake's
# differential IK: 50 runs.
name: quick start, singular wrist
base: ../compare/oblique_theta6_45.yaml
controllers: [coordinated, drake_diffik]
axes:
  initial_positions_deg.5: {linspace: [0, 180, 5]}     # start theta6 (deg)
  command.0.direction_deg: {linspace: [0, 90, 5]}      # rotation direction in the X6-Y6 plane (deg)
