# Do the benchmarks' tasks interfere? The baselines of pipelines/fidelity.yaml without ARL,
# for quick iteration on the benchmarks: SFT and DDQN with a small (M = 1000) and a large
# (M = 50000) uniform replay buffer, at the paper's settings (4 tasks of T = 5000 steps,
# 25 evaluation episodes), seeds 1 and 2. Expected if the tasks interfere (paper 2.6): SFT
# and the small buffer forget (F well above 0), the large buffer does not.
name: fidelity-dqn
benchmarks: [po, lf, rp]
seeds: [1, 2]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  sft:
    kind: sft
  ddqn-er:
    kind: ddqn
    params: {replay: er}
    grid: {M: [1000, 50000]}
reports:
  # P[m][n] of DDQN+ER, one box per buffer size; then the methods without a buffer
  - {kind: pnm_table, name: pnm-er, group_by: [benchmark, method, M], methods: [ddqn-er], layout: stacked}
  - {kind: pnm_table, name: pnm-other, group_by: [benchmark, method], methods: [sft], layout: stacked}
  - {kind: summary_table, name: pf, metrics: [P, F]}
  - {kind: curves}
