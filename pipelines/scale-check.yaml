# The held-out scale check of the paper's claim that ARL needs constant time and memory per
# task (issue 12): pushing objects with 16 tasks, one seed, ARL at the paper's settings
# against DDQN with uniform replay of 50000 transitions. Tasks 1-4 are the paper's cubes
# (red, blue, green, yellow); tasks 5-16 add twelve more saturated colours (`cube_colors`, a
# benchmark parameter); odd tasks are heavy, even ones light, as in the paper's order.
# `pipelines/scale-check-8.yaml` is its first half (8 tasks; its own stages, since a train
# stage's key holds the run's task count). This file ran once: 38.6 min on 2 cores with
# `-j 1` beside another run (docs/results.md, "The held-out scale check").
name: scale-check
benchmarks: [po]
seeds: [1]
defaults: {tasks: 16, task_steps: 5000, eval_episodes: 25}
bench:
  po:
    cube_colors: [[0.85, 0.12, 0.10], [0.12, 0.20, 0.85], [0.12, 0.75, 0.15], [0.85, 0.80, 0.10],
                  [0.90, 0.45, 0.08], [0.55, 0.12, 0.85], [0.10, 0.75, 0.80], [0.85, 0.12, 0.65],
                  [0.55, 0.85, 0.10], [0.10, 0.10, 0.55], [0.95, 0.45, 0.55], [0.55, 0.30, 0.10],
                  [0.50, 0.50, 0.10], [0.35, 0.60, 0.95], [0.70, 0.45, 0.95], [0.45, 0.90, 0.60]]
    heavy_tasks: [1, 3, 5, 7, 9, 11, 13, 15]
methods:
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000}
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 50000}
reports:
  - {kind: summary_table, metrics: [P, F]}
  - {kind: pnm_table, group_by: [benchmark, method]}
  - {kind: curves}
  - {kind: task_costs}
