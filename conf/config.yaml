# uavswarm: the default configuration. `python train.py algo=ppo rule=2`, `python evaluate.py`.
# The options of the groups algo, scenario, radio, antenna, geometry and eval, with every key and
# default, come from the code (uavswarm.workflows.config.hydra_nodes, registered by the entry
# points); conf/ holds only presets that change some values. `python train.py algo=cmaes --cfg job`
# prints the whole composed configuration.
defaults:
  - algo: ga
  - radio: standard
  - antenna: null_steering
  - scenario: progressing   # after antenna: a scenario preset may choose the antenna (override /antenna)
  - geometry: default       # uavswarm.physics.geometry.GeometryConfig() (geometry.max_speed_mps=5, ...)
  - eval: default           # uavswarm.workflows.config.EvalConfig() (eval.rules=[2], eval.quick=true, ...)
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
