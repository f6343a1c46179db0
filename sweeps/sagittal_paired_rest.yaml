# The claim of sweeps/sagittal_paired.yaml (support_gains.heel 1.0, no CoP gate: as tuned on
# seeds 100-149), the plans in the order the pitched-back falls need first (the session's
# time ran short: the forward walk ran from sagittal_paired.yaml, the rest from here).
#   hubowalk sweep sweeps/sagittal_paired_rest.yaml -o sagittal_paired_rest/
# 4 plans x 2 levels x 100 seeds = 800 runs.
name: support heel-pivot gain, claim seeds, the other plans
plans:
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
seeds: 100
roughness: [0.01, 0.015]
options:
  support_gains.heel: [1.0]
  support_gains.heel_inside: [0.0]
log: none
