# The quickstart job of the README: one benchmark (pushing objects), ARL against DDQN with
# experience replay, 4 short tasks, one seed. Needs the paper's stage runner (protocol).
name: quickstart
benchmarks: [po]
seeds: [1]
defaults: {tasks: 4, task_steps: 1000, eval_episodes: 10}
bench:
  po: {supersample: 2}
methods:
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 500, chi: 0.1, gen_ratio: 2, babble_steps: 2000}
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 5000}
reports:
  - {kind: pnm_table, group_by: [benchmark, method], layout: paper}
  - {kind: summary_table, metrics: [P, F]}
  - {kind: curves}
