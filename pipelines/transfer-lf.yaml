# The field's transfer measures and Continual World's task curves on line following: ARL
# with the paper's parameters and DDQN+ER-50000 at the paper's settings (4 tasks of T = 5000
# steps, 25 evaluation episodes), seeds 1-3. What each default adds (stages only; every
# train stage of the two methods keeps the key it has in paper-main and fidelity):
# - `eval_every: 1000`: every task evaluated greedily after every 1000 training steps
#   (`curve` stages: each task is trained a second time, byte for byte); `task_curves`
#   draws them, AUC and FT integrate them;
# - `eval_tasks: all` and `eval_initial: true`: every task after every training and by the
#   initial agent (P[m][n] for m > n and the column n = 0), which FWT compares;
# - INT and FT add a reference run of each task 2-4 alone (with its own curve), and FT and
#   AUC the random policy's and the scripted controller's scores that normalise the curves.
# docs/results.md, "Transfer and task curves on LF", reports what it gave.
name: transfer-lf
benchmarks: [lf]
seeds: [1, 2, 3]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25, eval_every: 1000, eval_tasks: all, eval_initial: true}
methods:
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 50000}
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 2, babble_steps: 10000}
reports:
  - {kind: summary_table, name: transfer, metrics: [P, F, BWT, FWT, INT, FT, AUC], interval: {method: t, level: 0.95}}
  - {kind: pnm_table, group_by: [benchmark, method]}
  - {kind: task_curves, interval: {method: t, level: 0.95}}
  - {kind: differences, against: {method: ddqn-er}, metrics: [P, F, BWT, FWT, INT, FT, AUC]}
  - {kind: curves}
