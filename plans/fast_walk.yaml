# Beyond the paper: how fast the built-in robot walks with the paper's gait and controllers.
# 300 mm strides every 650 ms: 1.66 km/h planned (KHR-3's Table I: 0 to 1.25 km/h), measured
# 1.62 km/h in steady walking in simulation on flat ground. The stride builds up and winds
# down over a step each way.
name: fast walk
defaults: {period: 0.65}
steps:
  - {stride: 0.0, repeat: 2}
  - {stride: 0.15}
  - {stride: 0.3, repeat: 16}
  - {stride: 0.15}
  - {stride: 0.0}
