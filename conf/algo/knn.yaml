# algo=knn: uavswarm.workflows.algorithms.knn.Params (tested equal to the dataclass defaults)
name: knn
k: 2               # the paper's best k for rule 1; sweep with `-m algo.k=1,2,3,5,8,15`
