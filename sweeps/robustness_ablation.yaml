# The README's ablation table, quick: each controller switched off in turn, 20 seeds per cell
# (the all-on row has 100 seeds: robustness_all_on.yaml; the full 100-seed ablation is
# robustness.yaml, 12000 runs). 5 plans x 3 levels x 7 controller sets x 20 seeds = 2100 runs
# (about 15 CPU-minutes). Read a difference of a few falls in 20 as noise. Run when step
# placement was on by default: `enable: [[step_placement]]` keeps it on in every set, as then
# (its "no step_placement" set is today's default).
#   hubowalk sweep sweeps/robustness_ablation.yaml -o robustness_ablation/
# The table it made in the README is of the defaults of commit 5021697 (before the load
# feed-forward and the support controller became defaults): run it there
# (`git checkout 5021697`) to get those rows again; today it ablates today's defaults.
name: robustness on rough ground, each controller off in turn (20 seeds)
plans:
  - ../plans/forward_walk.yaml
  - ../plans/marking_time.yaml
  - ../plans/side_step.yaml
  - ../plans/turning.yaml
  - ../plans/fast_walk.yaml
seeds: 20
roughness: [0.005, 0.01, 0.015]
disable: [[damping], [landing_orientation], [landing_timing], [zmp], [torso_attitude],
          [step_placement], [dcm]]
enable: [[step_placement]]
log: none
