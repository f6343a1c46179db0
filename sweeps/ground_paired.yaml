# The ground a landing foot found (landing.py), the claim: seeds 0-99 at 10 and 15 mm, paired
# with the same courses of sweeps/robustness_all_on.yaml on the code before (main 438237e;
# or this sweep with disable: [[ground_found]]). 5 plans x 2 levels x 100 seeds = 1000 runs.
#   hubowalk sweep sweeps/ground_paired.yaml -o ground_paired/
#   python benchmarks/paired.py robustness_all_on/results.csv ground_paired/results.csv
name: ground found at landings, claim seeds
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01, 0.015]
disable: [[]]
log: none
