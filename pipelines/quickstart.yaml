# The quickstart job of the README: one benchmark (pushing objects), ARL against DDQN with
# experience replay, 4 short tasks of 1000 steps, one seed. ARL is scaled down from the
# paper's defaults (K = 324, C = 2500, 10000 babbling steps) so that the whole job takes
# about a minute on 2 cores; pipelines/paper-main.yaml has the paper's settings.
name: quickstart
benchmarks: [po]
seeds: [1]
defaults: {tasks: 4, task_steps: 1000, eval_episodes: 10}
bench:
  po: {supersample: 2}
methods:
  arl:
    kind: arl
    params: {K: 100, C: 500, chi: 0.2, babble_steps: 2000, babble_max_steps: 2000, sleep_max_steps: 500}
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 5000}
reports:
  - {kind: pnm_table, group_by: [benchmark, method], layout: paper}
  - {kind: summary_table, metrics: [P, F]}
  - {kind: curves}
  - {kind: heatmaps}
  - {kind: centroids}
  - {kind: top_td}
