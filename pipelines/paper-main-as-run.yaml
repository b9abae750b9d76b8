# pipelines/paper-main.yaml with `profile: as-run` (pipelines/profiles/as-run.yaml: the authors'
# runs where the paper states another value) and another name, nothing else.
# The paper's main experiments (section 2.6, Tables 1-2): three benchmarks, DDQN with
# uniform (ER) and prioritized (PER) replay at four buffer sizes M, sequential fine-tuning
# (SFT) and ARL with the paper's parameters (K = 324, sigma0 = 1, C = 2500, chi = 0.1,
# ratio 2, 10000 babbling steps), 4 tasks of T = 5000 steps, 25 evaluation episodes, 3 seeds.
name: paper-main-as-run
profile: as-run
benchmarks: [po, lf, rp]
seeds: [1, 2, 3]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  ddqn-er:
    kind: ddqn
    params: {replay: er}
    grid: {M: [1000, 5000, 15000, 50000]}
  ddqn-per:
    kind: ddqn
    params: {replay: per, beta_steps: 5000}
    grid: {M: [1000, 5000, 15000, 50000]}
  sft:
    kind: sft
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000}
reports:
  # Table 1: P[m][n] of the baselines, one box per buffer size.
  - {kind: pnm_table, name: table1, group_by: [benchmark, method, M], methods: [ddqn-er, ddqn-per]}
  # Table 2: final performance P and forgetting F per benchmark and method.
  - {kind: summary_table, name: table2, metrics: [P, F]}
  # The same with backward transfer and 95 % t-intervals over the seeds (docs/reports.md).
  - {kind: summary_table, name: table2-intervals, metrics: [P, F, BWT], interval: {method: t, level: 0.95}}
  # Final returns normalised per task (random policy 0, scripted controller 1, `score` stages):
  # mean and IQM over tasks x seeds with stratified-bootstrap intervals, and the performance
  # profiles (rliable; docs/reports.md)
  - {kind: aggregate_scores, name: normalised}
  - {kind: performance_profile}
  # ARL's P[m][n] (first column of Table 3).
  - {kind: pnm_table, name: arl-pnm, group_by: [benchmark, method], methods: [arl]}
  - {kind: curves}
  - {kind: heatmaps}
