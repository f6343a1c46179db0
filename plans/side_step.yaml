# Beyond the paper: walking sideways to the left. The left foot steps 80 mm wider than the
# nominal spacing, the right foot closes up (side 0), four times: 0.32 m to the left.
name: side steps to the left
first_swing: left
defaults: {period: 0.9, dsp_ratio: 0.1, sway: 0.045}
steps:
  - {side: 0.08}
  - {side: 0.0}
  - {side: 0.08}
  - {side: 0.0}
  - {side: 0.08}
  - {side: 0.0}
  - {side: 0.08}
  - {side: 0.0}
