# The load feed-forward (compliance) on rough ground, paired: every seeded course walked with
# it (a default controller) and without it (disabled), the other controllers at their defaults.
# 5 plans x 1 level x 2 sets x 100 seeds = 1000 runs.
#   hubowalk sweep sweeps/compliance_paired.yaml -o compliance_paired/
name: load feed-forward on rough ground, paired
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01]
disable: [[], [compliance]]
log: none
