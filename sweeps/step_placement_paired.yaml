# Step placement (opt-in) on rough ground, paired: every seeded course walked with it and
# without it, the other controllers at their defaults (the DCM feedback on).
# 5 plans x 1 level x 2 sets x 100 seeds = 1000 runs; the same runs as the "all on" and
# "no step_placement" columns of sweeps/robustness_ablation_10mm.yaml.
#   hubowalk sweep sweeps/step_placement_paired.yaml -o step_placement_paired/
name: step placement on rough ground, paired
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01]
enable: [[], [step_placement]]
log: none
