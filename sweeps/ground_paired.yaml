# The ground a landing foot found (landing.py), the claim: seeds 0-99 at 10 mm, paired
# with the same courses of sweeps/robustness_all_on.yaml on the code before (main 438237e).
# 5 plans x 100 seeds = 500 runs.
#   hubowalk sweep sweeps/ground_paired.yaml -o ground_paired/
#   python benchmarks/paired.py robustness_all_on/results.csv ground_paired/results.csv
# With ground_found on (the claim ran its code as the default of a snapshot, the same runs:
# two courses' logs checked equal).
name: ground found at landings, claim seeds
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01]             # 0.015 as well for the full claim (not run: the machine was shared by 7)
disable: [[]]
enable: [[ground_found]]
log: none
