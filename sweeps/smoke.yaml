# A small sweep to try the command (a minute on a laptop): two plans, three seeds, two levels.
name: smoke
plans: [../plans/forward_walk.yaml, ../plans/marking_time.yaml]
seeds: 3
roughness: [0.005, 0.015]
disable: [[], [damping]]
log: none
