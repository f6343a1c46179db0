# Beyond the paper: walking a curve to the left, 15 degrees per step (the HUBO software's
# turn step) with 100 mm strides: twelve steps turn the robot by 180 degrees.
name: turning left
first_swing: left
defaults: {period: 0.8, stride: 0.1, turn: 15}
steps:
  - {repeat: 12}
  - {stride: 0.0, turn: 0}
