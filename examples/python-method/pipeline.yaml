# Your own method in a pipeline: a linear Q-learner in numpy (agents/linear_q.py) beside
# arlpipe's DDQN with experience replay, on pushing objects' four tasks, short. Run it with
#   arlpipe run examples/python-method/pipeline.yaml
# in an environment where `python -c "import arlpipe"` works (the package: pip install ./python),
# or name the interpreter with `python: PATH` here or ARLPIPE_PYTHON. Edit the agent and run
# again: only its stages re-run.
name: python-method
benchmarks: [po]
seeds: [1]
defaults: {tasks: 4, task_steps: 1000, eval_episodes: 10}
methods:
  linear-q:
    kind: python
    entry: agents/linear_q.py:Agent
    params: {gamma: 0.8}
    grid: {lr: [0.1, 0.5]}
  ddqn-er:
    kind: ddqn
    params: {replay: er, M: 5000}
reports:
  - {kind: pnm_table, group_by: [benchmark, method]}
  - {kind: summary_table, metrics: [P, F]}
