# Each default controller off in turn at 100 seeds per cell, at the 10 mm roughness (the
# issue's 95 % target), on the defaults of 2026-12-15 (session 5: the support controller's
# heel-pivot gain and the ground found among them): 5 plans x 10 controller sets x 100
# seeds = 5000 runs (about 50 CPU-minutes). The first set is the default controllers (the
# 10 mm rows of robustness_all_on.yaml); `zmp` acts only at the stop, so its set differs
# from the first only where a walk ends. Paired tables:
#   hubowalk sweep sweeps/robustness_defaults_off_10mm.yaml -o defaults_off_10mm/
#   python benchmarks/ablation_table.py defaults_off_10mm/results.csv
name: robustness at 10 mm, each default controller off in turn
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 100
roughness: [0.01]
disable: [[], [damping], [landing_orientation], [landing_timing], [zmp], [torso_attitude],
          [dcm], [compliance], [support], [ground_found]]
log: none
