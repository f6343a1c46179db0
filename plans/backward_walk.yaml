# Beyond the paper: walking backward (b and f both negative), 100 mm per step.
name: backward walk
defaults: {period: 0.8}
steps:
  - {stride: -0.1, repeat: 8}
  - {stride: 0.0}
