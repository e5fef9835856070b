name: ppo
num_envs: 4096
bc: true             # behaviour-cloning warm start on the GA data set
bc_rows: 300000
bc_epochs: 30
safety_rules: [3]    # rules on which PPO learns with every plan executed through the collision repair
iterations_fixed: 50   # phase 1: fixed start and jammer
iterations_random: 200 # phase 2: random starts and jammers
num_steps_per_env: 4
learning_rate: 0.0003
init_std: 0.1
logger: tensorboard  # tensorboard | wandb (offline unless WANDB_MODE says otherwise) | none
