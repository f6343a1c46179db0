# Fig. 6 of the paper: a step with b f < 0, where the swing ankle does not pass the
# support ankle (no t0): the pelvis x is a single cubic.
name: non-crossing profile (Fig. 6)
defaults: {period: 0.8, dsp_ratio: 0.0}
steps:
  - {stride: 0.1}     # b = 0, f = 100 mm
  - {stride: 0.2}     # b = 100, f = 200 mm (crossing)
  - {stride: -0.1}    # b = 200, f = -100 mm: b f < 0, lands behind without crossing
  - {stride: -0.1}    # b = -100, f = -100 mm: a backward crossing
  - {stride: 0.0}
