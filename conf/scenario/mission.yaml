name: mission
goal_x: 330.0          # the mission ends when the swarm's centroid x reaches it
max_epochs: 20
