# The paper's qualitative figures (section 2.7) on pushing objects: GMM centroids at the end
# of babbling and of each task (Fig. 6) and the 60 highest-|TD| samples of a wake phase of
# each task (Fig. 7), from one ARL run with the paper's parameters except the ratio of
# generated to real samples, 1 as Fig. 6's caption states ("easier for visualization").
name: paper-figures
benchmarks: [po]
seeds: [1]
defaults: {tasks: 4, task_steps: 5000, eval_episodes: 25}
methods:
  arl:
    kind: arl
    params: {K: 324, sigma0: 1.0, C: 2500, chi: 0.1, gen_ratio: 1, babble_steps: 10000}
reports:
  - {kind: centroids}
  - {kind: top_td, max_images: 60}
  - {kind: curves}
