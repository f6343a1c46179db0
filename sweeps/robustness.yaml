# The README's robustness table: how often KHR-3 falls on seeded random courses of bumps and
# pits, per plan and roughness, with all controllers and with each one switched off.
# 5 plans x 3 levels x 9 controller sets x 100 seeds = 13500 runs (the opt-in step placement:
# sweeps/step_placement_paired.yaml; load_transfer: sweeps/load_transfer_paired.yaml).
#   hubowalk sweep sweeps/robustness.yaml -o robustness/
name: robustness on rough ground
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.005, 0.01, 0.015]
disable: [[], [damping], [landing_orientation], [landing_timing], [zmp], [torso_attitude],
          [support], [dcm], [compliance]]
log: none
