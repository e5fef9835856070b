name: adaptive
target: [-250.0, 300.0]   # any direction: the scene is solved in the rotated corridor frame
jammer: [0.0, 500.0]
max_epochs: 20
swarms: 4
