# algo=cmaes: uavswarm.workflows.algorithms.cmaes.Params (CMAESConfig + task). Values = the dataclass
# defaults (tested): CMA-ES from the best of 25 GA generations, 2,550 evaluations per scene in all
name: cmaes
task: scenario     # scenario: run the chosen scenario; dataset: build a data set with CMA-ES as teacher
kind: discrete     # task=dataset: discrete | continuous
shard: null
num_shards: 1
budget: 2550       # evaluations per scene, the GA warm start included (the paper GA's 50 x 51)
population: null   # lambda; null: 4 + floor(3 ln G)
sigma0: 0.05       # initial step, a fraction of the cell
restarts: none     # none | local (restart a stalled scene from a random mean)
tol_sigma: 0.0001
stall_generations: 60
active: false      # active covariance update (negative weights for the worst half)
ga_generations: 25 # GA generations (population 50) before CMA-ES; 0: CMA-ES from the formation plan
polish: false      # gradient ascent from the best plan (one-epoch finals)
polish_steps: 50
