# Fig. 17 of the paper: forward walking with 800 ms steps and a step length that changes:
# 0 mm (start to 7.2 s), 70 mm (7.2 s to 14.4 s), 150 mm (after 14.4 s).
# A start phase of two periods (1.6 s) puts the changes exactly at the paper's times:
#   1.6 + 7 x 0.8 = 7.2;  7.2 + 9 x 0.8 = 14.4.
# The last step closes the feet (stride 0) so that the robot stops standing square.
name: forward walk (Fig. 17)
first_swing: right
start_duration: 1.6
defaults: {period: 0.8}
steps:
  - {stride: 0.0, repeat: 7}
  - {stride: 0.07, repeat: 9}   # from 7.2 s
  - {stride: 0.15, repeat: 8}   # from 14.4 s
  - {stride: 0.0}
