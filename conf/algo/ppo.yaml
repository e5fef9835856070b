# algo=ppo: uavswarm.workflows.algorithms.ppo.Params (PPOConfig + the environment's). Values = the
# dataclass defaults (tested). The run's seed is the top-level `seed`.
name: ppo
num_envs: 4096
bc: true             # behaviour-cloning warm start on the GA data set
bc_rows: 300000
bc_epochs: 30
bc_lr: 0.001
bc_batch: 4096
safety_rules: [3]    # rules on which PPO learns with every plan executed through the collision repair
iterations_fixed: 50   # phase 1: fixed start and jammer
iterations_random: 200 # phase 2: random starts and jammers
num_steps_per_env: 4
hidden_dims: [128, 128]
activation: elu
init_std: 0.1
learning_rate: 0.0003
num_learning_epochs: 4
num_mini_batches: 2
clip_param: 0.2
entropy_coef: 0.0
gamma: 0.99
lam: 0.95
desired_kl: 0.01
schedule: adaptive
save_interval: 50
logger: tensorboard  # tensorboard | wandb (offline unless WANDB_MODE says otherwise) | none
wandb_project: uavswarm
