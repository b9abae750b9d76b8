# Why does SFT (no buffer, lr / 10) forget less than DDQN+ER-1000 at the full lr? Both
# learning rates for both methods, on LF (the benchmark where it showed), seeds 1 and 2.
# The stages at the defaults are shared with pipelines/fidelity-dqn.yaml.
name: fidelity-sft-lr
benchmarks: [lf]
seeds: [1, 2]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  sft:
    kind: sft
    grid: {lr: [0.0001, 0.001]}
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 1000}
    grid: {lr: [0.0001, 0.001]}
reports:
  - {kind: summary_table, name: pf, metrics: [P, F]}
  - {kind: pnm_table, name: pnm, group_by: [benchmark, method, lr], layout: stacked}
