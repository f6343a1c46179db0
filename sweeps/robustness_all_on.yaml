# The 100-seed table with every controller on: 5 plans x 3 levels x 100 seeds = 1500 runs
# (about 15 CPU-minutes). The falls by first cause are in summary.csv's fall_causes.
#   hubowalk sweep sweeps/robustness_all_on.yaml -o robustness_all_on/
name: robustness on rough ground (all controllers on)
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.005, 0.01, 0.015]
disable: [[]]
log: none
