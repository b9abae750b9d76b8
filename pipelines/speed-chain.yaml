# One chain alone, for timing the threads inside a stage (docs/speed.md, "Threads inside a
# stage"): ARL with the paper's parameters on PO, seed 1, at the paper's settings; its stages
# are fidelity.yaml's (same keys). The other chains of the measurement are overrides:
#   arlpipe run pipelines/speed-chain.yaml -j 2 [--one-thread-per-stage] --cache DIR
#   … benchmarks=[lf]
#   … 'methods={ddqn-er: {kind: ddqn, params: {replay: er, M: 50000}}}'
name: speed-chain
benchmarks: [po]
seeds: [1]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000}
reports:
  - {kind: summary_table, name: pf, metrics: [P, F]}
