# one latency (frames) per neighbour slot, in agent order without the ego (default world: 3 vehicles + RSU)
name: per_link
taus: [1, 3, 5, 8]
drop: 0.0
seed: 0
