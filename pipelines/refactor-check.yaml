# A small pipeline that runs every benchmark and every method kind for a few hundred steps:
# run it before a refactor, then `arlpipe accept pipelines/refactor-check.yaml` after it.
# accept re-runs one stage per stage kind × benchmark × method kind with the new code and
# carries the cache over only if every output is byte-identical (docs/engine.md, "Refactoring").
name: refactor-check
benchmarks: [lf, po, rp]
seeds: [1]
defaults: {tasks: 2, task_steps: 300, eval_episodes: 3}
methods:
  arl:
    kind: arl
    params: {K: 16, C: 100, babble_steps: 300, babble_max_steps: 200, sleep_max_steps: 100}
  ddqn-per:
    kind: ddqn
    params: {replay: per, M: 500, beta_steps: 300}
  dqn:
    kind: dqn
    params: {M: 500}
  sft:
    kind: sft
reports:
  - {kind: summary_table, metrics: [P, F]}
