name: mission
goal_x: 330.0          # the mission ends when the swarm's centroid x reaches it
max_epochs: 20
swarms: 10             # how many of the test inputs fly it
