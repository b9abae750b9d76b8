# Your own environments: four MiniGrid tasks as one continual sequence (a benchmark of kind
# gymnasium), learned by arlpipe's DDQN with a 50000-transition buffer, by sequential
# fine-tuning and by ARL, as on the paper's benchmarks. Needs an interpreter with the arlpipe
# package and minigrid (`pip install ./python minigrid`), named by ARLPIPE_PYTHON, `python:`
# or the active venv:
#   arlpipe run examples/minigrid/pipeline.yaml
# The observation is MiniGrid's 7 × 7 × 3 view (ImgObsWrapper: object, colour and state
# indices as uint8), which arlpipe's learners take as value / 255.
name: minigrid
benchmarks: [minigrid]
seeds: [1, 2, 3]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 10}
bench:
  minigrid:
    kind: gymnasium
    label: "MiniGrid"
    tasks:
      - {id: "minigrid:MiniGrid-Empty-5x5-v0", wrappers: ["minigrid.wrappers:ImgObsWrapper"]}
      - {id: "minigrid:MiniGrid-LavaGapS5-v0", wrappers: ["minigrid.wrappers:ImgObsWrapper"]}
      - {id: "minigrid:MiniGrid-DoorKey-5x5-v0", wrappers: ["minigrid.wrappers:ImgObsWrapper"]}
      - {id: "minigrid:MiniGrid-Unlock-v0", wrappers: ["minigrid.wrappers:ImgObsWrapper"]}
methods:
  ddqn-er-50000:
    kind: ddqn
    params: {replay: er, M: 50000}
  sft:
    kind: sft
  arl:
    kind: arl
reports:
  - {kind: pnm_table, group_by: [benchmark, method], layout: paper}
  - {kind: summary_table, metrics: [P, F], interval: {method: t, level: 0.95}}
