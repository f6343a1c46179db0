# The part of the robustness table that 100 seeds per cell were run for: all controllers,
# and without each default controller beyond the paper's four (torso attitude, support, DCM,
# the load feed-forward; the opt-in step placement: step_placement_paired.yaml).
# 5 plans x 3 levels x 5 controller sets x 100 seeds = 7500 runs (about 90 CPU-minutes).
#   hubowalk sweep sweeps/robustness_core.yaml -o robustness_core/
name: robustness on rough ground (all controllers, and without each one beyond the paper)
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.005, 0.01, 0.015]
disable: [[], [torso_attitude], [support], [dcm], [compliance]]
log: none
