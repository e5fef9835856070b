# Local parallelism with joblib: `python train.py -m hydra/launcher=local_parallel algo=knn,rf,xgb rule=1,2,3`
defaults:
  - joblib

n_jobs: 2
