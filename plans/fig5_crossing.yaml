# Fig. 5 of the paper: b1 = 100, f1 = 400, b2 = 400, f2 = 200 mm. The swing ankle passes
# the support ankle (b f > 0), so the pelvis x is two cubics that meet at t0.
# Zero double support, so that the steps are the paper's equations exactly.
name: crossing profile (Fig. 5)
defaults: {period: 0.8, dsp_ratio: 0.0}
height: 0.62       # the 400 mm stride needs the pelvis 20 mm lower than the default
steps:
  - {stride: 0.1}    # b = 0,   f = 100 mm
  - {stride: 0.4}    # step 1 of the figure: b1 = 100, f1 = 400 mm
  - {stride: 0.2}    # step 2 of the figure: b2 = 400, f2 = 200 mm
  - {stride: 0.0}    # close the feet
