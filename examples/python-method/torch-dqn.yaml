# A PyTorch double DQN with experience replay (agents/torch_dqn.py) beside arlpipe's native
# DDQN+ER at the same settings (the paper's: 3 × 256 hidden, lr 1e-3, γ 0.8, batch 32, M 5000),
# on pushing objects' four tasks. Optional: needs `pip install torch` in the interpreter
# (ARLPIPE_PYTHON); CI does not run it. docs/results.md has what it gave and what it cost.
name: torch-dqn
benchmarks: [po]
seeds: [1]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  torch-ddqn:
    kind: python
    entry: agents/torch_dqn.py:Agent
    params: {M: 5000}
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 5000}
reports:
  - {kind: pnm_table, group_by: [benchmark, method], layout: paper}
  - {kind: summary_table, metrics: [P, F]}
