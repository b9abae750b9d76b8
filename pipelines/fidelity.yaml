# Do the benchmarks show what the paper is about (section 2.6)? SFT, DDQN+ER with a small
# (M = 1000) and a large (M = 50000) buffer, and ARL with the paper's parameters, at the
# paper's settings (4 tasks of T = 5000 steps, 25 evaluation episodes), seeds 1-3.
# docs/fidelity.md says which of the paper's claims hold. The stages of the
# baselines are shared with pipelines/fidelity-dqn.yaml (same keys). pipelines/fidelity-as-run.yaml
# is this file with `profile: as-run` (the authors' runs) and another name, nothing else.
name: fidelity
benchmarks: [po, lf, rp]
seeds: [1, 2, 3]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  sft:
    kind: sft
  ddqn-er:
    kind: ddqn
    params: {replay: er}
    grid: {M: [1000, 50000]}
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000}
reports:
  # P[m][n] of DDQN+ER, one box per buffer size; then the methods without a buffer
  - {kind: pnm_table, name: pnm-er, group_by: [benchmark, method, M], methods: [ddqn-er], layout: stacked}
  - {kind: pnm_table, name: pnm-other, group_by: [benchmark, method], methods: [sft, arl], layout: stacked}
  - {kind: summary_table, name: pf, metrics: [P, F]}
  # the same with 95 % t-intervals over the seeds, and the returns normalised per task
  # (random policy 0, scripted controller 1): mean and IQM with stratified-bootstrap intervals
  - {kind: summary_table, name: pf-intervals, metrics: [P, F], interval: {method: t, level: 0.95}}
  - {kind: aggregate_scores}
  # every method's P and F minus the large buffer's, paired seed by seed (claims (b) and (d))
  - {kind: differences, against: {method: ddqn-er, params: {M: 50000}}}
  - {kind: curves}
