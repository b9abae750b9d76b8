# The engine's own cheap benchmark: runs in well under a second, no simulator needed.
#   arlpipe run pipelines/toy.yaml && arlpipe plan pipelines/toy.yaml
name: toy
benchmarks: [toy]
seeds: [1, 2]
defaults: {tasks: 3, task_steps: 100, eval_episodes: 5}
bench:
  toy: {work_ms: 0}
methods:
  sum:
    kind: toy_sum
    params: {lr: 0.1, babble_steps: 32}
    grid: {lr: [0.1, 0.2]}
  max:
    kind: toy_max
reports:
  - {kind: pnm_table, group_by: [benchmark, lr]}
  - {kind: summary_table, metrics: [P, F]}
