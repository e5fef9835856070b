# uavswarm: the default configuration. `python train.py algo=ppo rule=2`, `python evaluate.py`.
defaults:
  - algo: ga
  - radio: standard
  - antenna: null_steering
  - scenario: progressing   # after antenna: a scenario preset may choose the antenna (override /antenna)
  - _self_

rule: 2            # collision rule: 1, 2 or 3 (an int key, not a config group)
seed: 0
device: cpu        # cpu | cuda | cuda:k
dtype: float32     # float32 | float64 (not for ppo: its environment is float32)
links: routed      # routed (as released: edges on the all-pairs shortest paths) | all
continuous_rule3: true   # rule 3 by the continuous closest approach (false: at the timeslots, as released)
compile: false     # radio kernel through torch.compile: ~2x kernel and env throughput, after seconds of compiling
threads: auto      # torch intra-op threads: auto (the usable cores divided among the uavswarm processes and
                   # the launcher's parallel jobs) or an int (uavswarm.threads)
out_dir: results   # where evaluate.py writes its tables, samples and figures
artifacts_dir: artifacts   # data sets, models and policies that evaluate.py finds
dataset: full      # full: the 305,760-row GA data sets (generated when missing); small: the shipped ones
teacher: auto      # the planner of the discrete training sets: auto (per rule: exhaustive, ga, exhaustive) |
                   # exhaustive (the exact grid optimum) | ga (the paper's) | cmaes

geometry:          # uavswarm.physics.geometry.GeometryConfig (values = its defaults, tested)
  timeslots: 6
  timeslot_s: 2.23
  max_speed_mps: 20.0
  start_cell: {x_min: 0.0, x_max: 60.0, y_min: 0.0, y_max: 60.0}
  target_cell: {x_min: 60.0, x_max: 120.0, y_min: 0.0, y_max: 60.0}
  corridor_shift_m: 60.0
  grid_n: 4
  jammer_y_m: 500.0
  jammer_x_range_m: [0.0, 120.0]

eval:              # uavswarm.workflows.config.EvalConfig (values = its defaults, tested)
  rules: [1, 2, 3]
  algorithms: [ga, cmaes, exhaustive, knn, rf, xgb, ppo, random]
  repair: true               # supervised learners and PPO also with the collision repair, as separate rows
  test_inputs: null          # csv of test inputs; null: the authors' (assets/paper_test_inputs.csv)
  max_inputs: null           # use only the first k test inputs (tiny runs)
  quick: false               # smoke run: learners fit on the shipped small data sets (about 40 s)
  small_ppo_iterations: 40   # PPO iterations per phase when evaluate.py trains a stand-in policy itself
  small_ppo_envs: 1024
  figures: true
  resume: true               # continue an interrupted run of this configuration in out_dir (false: start over)

hydra:
  callbacks:
    failure_report:        # a sweep's failed jobs, reported as they end (the others go on)
      _target_: uavswarm.workflows.sweeps.FailureReport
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
