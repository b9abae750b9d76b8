# Does ARL learn a new LF ground colour (issue 35)? The items ablation (arl-items.yaml) found
# that the novelty gate loses green and that the earlier annealer learns each task further;
# here both are switched back together (argmax query, factor 0.9, three loops, reset), beside
# ARL at its defaults, on the paper's 3600-value input (12 x 100 x 3; the plain ARL is fidelity.yaml's, same keys);
# seeds 1-3, the paper's settings. docs/fidelity.md reads it.
name: arl-lf
benchmarks: [lf]
seeds: [1, 2, 3]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000}
  arl-argmax-0.9:           # items 2 and 3 back: L's argmax, factor 0.9, three loops, reset
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000, query_gate: null,
             sigma_factor: 0.9, anneal_carry_loop: false, anneal_keep_state: false}
reports:
  - {kind: pnm_table, name: pnm, group_by: [benchmark, method], layout: stacked}
  - {kind: summary_table, name: pf, metrics: [P, F], interval: {method: t, level: 0.95}}
  - {kind: differences, against: {method: arl}}
  - {kind: curves}
