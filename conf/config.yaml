# uavswarm: the default configuration. `python train.py algo=ppo rule=2`, `python evaluate.py`.
defaults:
  - algo: ga
  - scenario: progressing
  - radio: standard
  - antenna: null_steering
  - _self_

rule: 2            # collision rule: 1, 2 or 3 (an int key, not a config group)
seed: 0
device: cpu        # cpu | cuda | cuda:k
dtype: float32     # float32 | float64
compile: false     # radio kernel through torch.compile: ~2x kernel and env throughput, after seconds of compiling
out_dir: results   # where evaluate.py writes its tables, samples and figures
artifacts_dir: artifacts   # data sets, models and policies that evaluate.py finds
dataset: full      # full: the 305,760-row GA data sets (generated when missing); small: the shipped ones

eval:
  rules: [1, 2, 3]
  algorithms: [ga, knn, rf, xgb, ppo, random]
  repair: true               # supervised learners also with the collision repair, as separate rows
  test_inputs: null          # csv of test inputs; null: the authors' (assets/paper_test_inputs.csv)
  max_inputs: null           # use only the first k test inputs (tiny runs)
  small_ppo_iterations: 40   # PPO iterations per phase when evaluate.py trains a small policy itself
  small_ppo_envs: 1024
  figures: true

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [artifacts_dir, out_dir, dataset, hydra/launcher, hydra.sweep.dir, hydra.run.dir]
