# The paper's ARL ablation (section 2.8, Table 3): each parameter varied alone, the others
# at the paper's values: the initial adaptation radius sigma0, the replay fraction chi, the
# number of sleep phases per task (each task of T = 5000 cut into that many cycles of wake
# min(C, T/n), sleep, wake to the cycle's end; C = 2500), the ratio of
# generated to real samples, and the discount gamma (the paper's 0.8 against the 0.1 of the
# authors' ARL code).
name: paper-ablation
benchmarks: [po, lf, rp]
seeds: [1, 2, 3]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  arl-sigma0:
    kind: arl
    grid: {sigma0: [1.0, 0.5, 2.0, 3.0]}
  arl-chi:
    kind: arl
    grid: {chi: [0.1, 0.2, 0.3, 0.5]}
  arl-sleeps:
    kind: arl
    grid: {sleeps_per_task: [1, 2, 3]}
  arl-ratio:
    kind: arl
    grid: {gen_ratio: [2, 3, 1]}
  arl-gamma:
    kind: arl
    grid: {gamma: [0.8, 0.1]}
reports:
  - {kind: pnm_table, name: table3-sigma0, group_by: [benchmark, sigma0], methods: [arl-sigma0]}
  - {kind: pnm_table, name: table3-chi, group_by: [benchmark, chi], methods: [arl-chi]}
  - {kind: pnm_table, name: table3-sleeps, group_by: [benchmark, sleeps_per_task], methods: [arl-sleeps]}
  - {kind: pnm_table, name: table3-ratio, group_by: [benchmark, gen_ratio], methods: [arl-ratio]}
  - {kind: pnm_table, name: table3-gamma, group_by: [benchmark, gamma], methods: [arl-gamma]}
  - {kind: summary_table, metrics: [P, F]}
  # Table 3 as a figure: P and F against each axis, 95 % t-intervals as error bars.
  - {kind: ablation_plot, name: table3-plot, interval: {method: t, level: 0.95}}
