# algo=cmaes: uavswarm.workflows.algorithms.cmaes.Params (CMAESConfig + task). Values = the dataclass
# defaults (tested): 10 GA generations, then CMA-ES from the GA's best with a wide step and a large
# population, 2,550 evaluations per scene in all; under rules 2 and 3 every candidate scored through
# the repair, at about the GA's wall time (by_rule; rule 3's budget grows with the swarm's genes).
name: cmaes
task: scenario     # scenario: run the chosen scenario; dataset: build a data set with CMA-ES as teacher
kind: discrete     # task=dataset: discrete | continuous
shard: null
num_shards: 1
budget: 2550       # evaluations per scene, the GA warm start included (the paper GA's 50 x 51)
population: 20     # lambda; null: 4 + floor(3 ln G)
sigma0: 0.15       # initial step, a fraction of the cell
restarts: none     # none | local (restart a stalled scene from a random mean) | ipop (3 searches, lambda doubling)
tol_sigma: 0.0001
stall_generations: 60
active: true       # active covariance update (negative weights for the worst half)
ga_generations: 10 # GA generations (population 50) before CMA-ES; 0: CMA-ES from the formation plan
polish: false      # gradient ascent from the best plan (one-epoch finals)
polish_steps: 50
repair: 0          # push-apart rounds of the repair each candidate is scored through (rules 2-3, continuous finals); 0: none
budget_genes: 0    # the gene count the CMA-ES budget is set for (G genes get budget * G / budget_genes); 0: as given
by_rule:           # per collision rule, the settings that differ from those above; {} for none
  rule2: {ga_generations: 5, budget: 1200, repair: 15}
  rule3: {ga_generations: 0, budget: 500, repair: 40, budget_genes: 8}
