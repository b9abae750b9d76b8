# Interference, shown directly: one DDQN+ER-5000 per benchmark trained on task 1, then on
# task 2 (its buffer of 5000 = one task then holds task 2 alone), evaluated on all four
# tasks after each (`eval_tasks: all`). A task solved before it was trained on (cells below
# the diagonal) transfers zero-shot; a task-1 score that falls after task 2 is forgetting.
name: transfer-probe
benchmarks: [po, lf, rp]
seeds: [1]
defaults: {tasks: 2, task_steps: 5000, eval_episodes: 25, eval_tasks: all}
methods:
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 5000}
reports:
  - {kind: pnm_table, name: transfer, group_by: [benchmark, method]}
