# A small search over two PPO settings of the shipped EMAC recipe (docs/cluster.md):
#   uavcover sweep sweeps/example.yaml                     # here, one trial after another
#   uavcover sweep sweeps/example.yaml --ray auto          # on the cluster `ray start` made
# 4 points x 2 training seeds = 8 trials; running the command again resumes.
algo: emac-ppo
task: {size: 12, agents: 3, max_steps: 60}      # any task field (uavcover/env/config.py)
train: {envs: 32, eval_every: 100}              # settings every trial shares (as --set)
budget: {episodes: 600}                          # or {time_limit_s: 60}, or both
grid:
  lr: [0.0003, 0.0007]
  entropy_coef: [0.0, 0.01]
seeds: [0, 1]
eval: {trials: 50, seed: 5000}                   # held-out seeds 5000 .. 5049
