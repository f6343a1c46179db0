# Beyond the paper: a slow walk with a long double support (half of each 1.6 s period),
# where the pelvis glides between the feet while both stand.
name: long double support
defaults: {period: 1.6, dsp_ratio: 0.5, sway: 0.06}
steps:
  - {stride: 0.15, repeat: 6}
  - {stride: 0.0}
