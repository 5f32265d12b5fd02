# The sweep docs/cluster.md times: 2 workers against 1 (and against no Ray at all).
#   uavcover sweep sweeps/speedup.yaml --ray local --workers 1 --out logs/sweep-w1
#   uavcover sweep sweeps/speedup.yaml --ray local --workers 2 --out logs/sweep-w2
# 4 points x 2 seeds = 8 short trials (320 training episodes each).
algo: emac-ppo
task: {size: 12, agents: 3, max_steps: 60}
train: {envs: 16, eval_every: 80, eval_episodes: 16}
budget: {episodes: 320}
grid:
  lr: [0.0003, 0.0007]
  entropy_coef: [0.0, 0.01]
seeds: [0, 1]
eval: {trials: 20, seed: 5000}
