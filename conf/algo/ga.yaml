name: ga
task: scenario     # scenario: run the chosen scenario; dataset: build the GA data set for the rule
kind: discrete     # task=dataset: discrete (12,740 runs) | continuous (the test inputs)
shard: null        # task=dataset: this job's shard (with num_shards > 1; the last one merges)
num_shards: 1
population: 50
generations: 50
cxpb: 0.9
mutpb: 0.3
tournament_size: 3
crossover: swap    # swap (released) | sbx | blend
mutation: resample # resample (released) | gaussian
elitism: 1
