# Seed ch. 7.2.1, Figs 7.1-7.3: N = 500 unicycles cross a 15 x 15 km workspace with three obstacles
# in 22 h. The seed gives the initial density g0, the goal g and the obstacles only as figures
# (Fig 7.1, "three obstacles (solid black)"), so their numbers below are chosen: g0 in one corner,
# g in the opposite one, a round obstacle on the straight line between them (the swarm must go round
# it, Fig 7.2(d) trajectories bend) and two blocks that narrow the corridors on either side.
# Every number says where it comes from: "seed <section/figure/equation>" or "chosen: <reason>".
name: ch7_obstacles
units: {length: km, time: h}                  # seed 7.2.1 states km and hr; weights assume them
workspace: {x: [0, 15], y: [0, 15]}           # seed 7.2.1: W = [0, L] x [0, L], L = 15 km
grid: {nx: 30, ny: 30}                        # seed 7.2.1: X = 900 collocation points = 30 x 30 (0.5 km cells)
time:
  horizon: 22.0                               # seed 7.2.1: time interval (0, 22] hr
  plan_dt: 1.0                                # seed 7.2.1: delta t = 1 hr, K = 22
  control_dt: 0.000833333333333333            # seed 7.2.1: integration step delta t = 3 s (= 1/1200 h)
  tick: 0.05                                  # chosen: 3 min of sim time per sim_clock tick (60 control steps)
obstacles:                                    # seed Fig 7.1 shows three; shapes and sizes chosen:
  - {type: circle, center: [7.75, 7.75], radius: 1.2}                          # chosen: on the g0 -> g diagonal
  - {type: polygon, points: [[2.5, 9.5], [5.0, 9.5], [5.0, 11.0], [2.5, 11.0]]}  # chosen: bounds the upper-left corridor (2 km wide)
  - {type: polygon, points: [[9.5, 2.5], [11.0, 2.5], [11.0, 5.0], [9.5, 5.0]]}  # chosen: bounds the lower-right corridor (2 km wide)
agents:
  count: 500                                  # seed 7.2.1: N = 500
  model: unicycle                             # seed (7.1)
  speed: 0.7                                  # seed 7.2.1: v_i = 0.7 km/hr
  max_turn_rate: 0.52                         # seed 7.2.1: omega_max = 0.52 rad/s
  noise_sigma: 0.0                            # seed (7.1): deterministic unicycle
  comm_radius: 2.0                            # chosen: 4 grid cells; keeps the swarm (sigma ~1 km blobs, N = 500) connected while a spread-out swarm hears d << N neighbours
  kde_bandwidth: 0.5                          # chosen: one grid cell; Silverman's 2-D rule sigma*N^(-1/6) = 0.36-0.5 km for sigma = 1-1.4 km, N = 500
  lookahead: 0.05                             # chosen: delta t of (5.1) = one tick (3 min), 5 % of a plan frame
initial:                                      # seed Fig 7.1(a) g0; numbers chosen: lower-left corner
  gmm: [{weight: 1.0, mean: [4.0, 4.0], cov: [[0.8, 0.0], [0.0, 0.8]]}]   # chosen: one Gaussian at (4, 4) km, sigma 0.89 km
goal:                                         # seed Fig 7.1(b) g; numbers chosen: upper-right, 10.6 km from g0: 0.7 km/h x 22 h = 15.4 km leaves room to go round the circle
  gmm: [{weight: 1.0, mean: [11.5, 11.5], cov: [[1.0, 0.0], [0.0, 1.0]]}]   # chosen: one Gaussian at (11.5, 11.5) km, sigma 1 km
objective:
  type: navigation                            # seed (7.3): KL to goal + obstacles + energy
  weights: {kl: 20.0, obstacle: 0.1, energy: 1.0}   # seed 7.2.1: w_d = 20, w_r = 0.1, w_e = 1
  obstacle: {eta: 1.0, rho0: 1.0}             # chosen (seed gives no eta, rho0 for (5.3)): eta = 1, felt within 1 km = 2 cells
control:
  rho0: 1.0                                   # chosen: agents feel obstacles within 1 km, twice the KDE bandwidth
planner:
  method: direct                              # seed 7.2.1: GMM + SQP (the direct method of 6.1); --method indirect also works
  components: 6                               # seed 7.2.1: z = 6 mixture components
  basis: 6                                    # chosen: 6 x 6 hat functions if run with --method indirect
  max_iter: 200                               # chosen: iteration cap, enough for the optimiser to stall on this grid
sim: {mode: lockstep, stale_timeout: 60.0}    # chosen: deterministic lockstep; 60 s wall before an agent is stale (at full scale a host of 25 robots took > 10 s per tick on 2 loaded cores and its robots were dropped)
seed: 1                                       # chosen: RNG seed for sampling g0 and noise
