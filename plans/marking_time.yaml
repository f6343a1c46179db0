# Fig. 16 of the paper: marking time (stepping in place) with a period that changes.
# Periods 750, 850, 950 ms with Sy 47, 60, 67 mm; 40 % more sway in the first step.
# The paper changes the period at 4.875 s (A), 10.825 s (B) and 16.525 s (C). With a start
# phase of 1.5 first periods (1.125 s, the default), whole steps land exactly there:
#   1.125 + 5 x 0.750 = 4.875   (A: 750 -> 850 ms)
#   4.875 + 7 x 0.850 = 10.825  (B: 850 -> 950 ms)
#  10.825 + 6 x 0.950 = 16.525  (C)
# The paper does not say what period follows C; this plan goes back to 850 ms for six steps
# (a decrease, to show continuity both ways), then stops.
name: marking time (Fig. 16)
first_swing: right
defaults: {stride: 0.0}
steps:
  - {period: 0.75, sway: 0.0658}          # first step: 1.4 x 47 mm
  - {period: 0.75, sway: 0.047, repeat: 4}
  - {period: 0.85, sway: 0.060, repeat: 7}  # A at 4.875 s
  - {period: 0.95, sway: 0.067, repeat: 6}  # B at 10.825 s
  - {period: 0.85, sway: 0.060, repeat: 6}  # C at 16.525 s
