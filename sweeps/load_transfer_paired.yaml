# The load transfer on rough ground, the claim at 10 and 15 mm: seeds 0-99 (the tuning used
# 100-139), the other controllers at their defaults; each course pairs with the same course of
# sweeps/robustness_all_on.yaml (the default controllers, the same plan, seed and roughness).
# 5 plans x 2 levels x 100 seeds = 1000 runs.
#   hubowalk sweep sweeps/load_transfer_paired.yaml -o load_transfer_paired/
name: load transfer on rough ground, paired with the defaults
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01, 0.015]
enable: [[load_transfer]]
log: none
