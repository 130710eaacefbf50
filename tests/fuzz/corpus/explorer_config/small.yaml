method:
  name: frontier2d-value
map:
  resolution_m: 0.1
tour:
  atsp:
    seed: 3
    runs: 2
explorer:
  landmark_queries: [stairs, door]
