# algo=ga: uavswarm.workflows.algorithms.ga.Params (GAConfig + task). Values = the dataclass defaults (tested).
name: ga
task: scenario     # scenario: run the chosen scenario; dataset: build the GA data set for the rule
kind: discrete     # task=dataset: discrete (12,740 runs) | continuous (the test inputs)
shard: null        # task=dataset: this job's shard (with num_shards > 1; the last one merges)
num_shards: 1
population: 50
generations: 50
cxpb: 0.9          # probability that a pair of parents is crossed
mutpb: 0.3         # probability that an individual is mutated
tournament_size: 3
crossover: swap    # swap (released) | sbx | blend
swap_prob: 0.5
sbx_eta: 15.0
blend_alpha: 0.5
mutation: resample # resample (released) | gaussian
gene_mutpb: 0.25
gaussian_sigma: 0.1
elitism: 1
early_stop_patience: null
early_stop_rtol: 1.0e-06
polish: false      # polish the best plan by gradient ascent through the kernel (one-epoch finals)
polish_steps: 50
