# algo=ppo: uavswarm.workflows.algorithms.ppo.Params (PPOConfig + the environment's). Values = the
# dataclass defaults (tested). The run's seed is the top-level `seed`.
name: ppo
num_envs: 4096
bc: true             # behaviour-cloning warm start
bc_drawn_rules: [2]  # rules cloning bc_scenes scenes drawn as the environment draws them, taught by CMA-ES; others: the discrete set
bc_scenes: 4000
bc_rows: 300000
bc_epochs: 30
bc_lr: 0.001
bc_batch: 4096
bc_min_steps: 2000   # a small data set (under 8 full batches: a world's 2,000 scenes) is cloned for at least this many steps
safety_rules: [2, 3] # rules on which PPO learns with every plan executed through the collision repair
eval_interval: 25    # the learning curve on the test scenes every this many iterations (no effect on the policy)
mode: epoch          # epoch: one decision per scene (the finals) | timeslot: a world's closed loop, a step per timeslot
iterations_fixed: 0    # phase 1 (the paper's: 50): fixed start and jammer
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
