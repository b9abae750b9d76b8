# design.md's example: ARL's replay fraction chi on the three benchmarks, 3 seeds.
# A zip group ties the wake-phase length C to chi; exclude drops one combination.
name: ablation-chi
benchmarks: [po, lf, rp]
seeds: [1, 2, 3]
defaults: {tasks: 4, task_steps: 5000}
methods:
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000}
    grid: {chi: [0.1, 0.2, 0.3, 0.5], C: [2500, 2500, 1000, 1000]}
    zip: [[chi, C]]
    exclude: [{chi: 0.5, C: 1000}]
reports:
  - {kind: pnm_table, group_by: [benchmark, chi], layout: paper}
  - {kind: summary_table, metrics: [P, F]}
  - {kind: curves}
