# Which of issue 22's ARL items matter (docs/fidelity.md): ARL at its defaults (one sleep per
# task, the novelty gate, the authors' annealer) against ARL with each of them switched back
# alone to this project's earlier reading, on LF and PO, seeds 1-2, at the paper's settings.
# The `arl` runs are the same stages as fidelity.yaml's ARL (same keys).
name: arl-items
benchmarks: [po, lf]
seeds: [1, 2]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000}
  arl-two-sleeps:           # item 1 back: a sleep whenever C are buffered (two per task)
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000, sleeps_per_task: null}
  arl-argmax:               # item 2 back: the query component is always L's argmax
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000, query_gate: null}
  arl-anneal-0.9:           # item 3 back: factor 0.9, three loops per level, reset at each sleep
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000,
             sigma_factor: 0.9, anneal_carry_loop: false, anneal_keep_state: false}
reports:
  - {kind: pnm_table, name: pnm, group_by: [benchmark, method], layout: stacked}
  - {kind: summary_table, name: pf, metrics: [P, F]}
  - {kind: curves}
