# Each controller off in turn at 100 seeds per cell, at the 10 mm roughness (the issue's 95 %
# target): 5 plans x 8 controller sets x 100 seeds = 4000 runs (~40 CPU-minutes). The full
# grid over 5/10/15 mm is sweeps/robustness.yaml. Run when step placement was on by default:
# `enable: [[step_placement]]` keeps it on in every set, as then (its "no step_placement" set
# is today's default).
#   hubowalk sweep sweeps/robustness_ablation_10mm.yaml -o robustness_ablation_10mm/
# The table it made in the README is of the defaults of commit 5021697 (before the load
# feed-forward and the support controller became defaults): run it there
# (`git checkout 5021697`) to get those rows again; today it ablates today's defaults.
name: robustness at 10 mm, each controller off in turn
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01]
disable: [[], [damping], [landing_orientation], [landing_timing], [zmp], [torso_attitude],
          [step_placement], [dcm]]
enable: [[step_placement]]
log: none
