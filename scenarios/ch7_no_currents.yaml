# Seed ch. 7.2.2-7.2.3, Figs 7.9, 7.10 (direct) and 7.13, 7.14 (indirect): the ch7_currents.yaml
# problem WITHOUT the current field (the seed's "case with no currents"). Everything else is
# identical to ch7_currents.yaml; see its header for where the chosen densities and obstacles come
# from. The seed: without currents "most agents travel above the right-most obstacle since that path
# offers the shortest, and consequently, optimal distance to the goal distribution".
# Every number says where it comes from: "seed <section/figure/equation>" or "chosen: <reason>".
name: ch7_no_currents
units: {length: km, time: h}                  # seed 7.2.2 states km and hr; weights assume them
workspace: {x: [0, 20], y: [0, 16]}           # seed 7.2.2: W = [0, Lx] x [0, Ly], Lx = 20 km, Ly = 16 km
grid: {nx: 35, ny: 28}                        # chosen: square 0.571 km cells, X = 980 ~ the X = 900 of 7.2.1 (the seed gives no X for 7.2.2)
time:
  horizon: 15.0                               # seed 7.2.2: t0 = 0, tf = 15 hr
  plan_dt: 1.0                                # seed 7.2.1 (same numerical method): delta t = 1 hr, K = 15
  control_dt: 0.000833333333333333            # seed 7.2.1: integration step delta t = 3 s (= 1/1200 h)
  tick: 0.05                                  # chosen: 3 min of sim time per sim_clock tick (60 control steps)
obstacles:                                    # seed Fig 7.7 (M obstacles; "right-most" implies several); chosen: three
  - {type: polygon, points: [[6.0, 10.5], [8.0, 10.5], [8.0, 14.5], [6.0, 14.5]]}   # chosen: upper-left block; with the next one leaves a 4 km gate at x = 6-8
  - {type: polygon, points: [[6.0, 2.0], [8.0, 2.0], [8.0, 6.5], [6.0, 6.5]]}       # chosen: lower-left block
  - {type: polygon, points: [[11.5, 4.5], [14.0, 4.5], [14.0, 9.5], [11.5, 9.5]]}   # chosen: the right-most obstacle; centre y = 7 lies below the g0-g line (y = 7.6 there), so the path above is the shorter
agents:
  count: 500                                  # seed 7.2.2: N = 500
  model: single_integrator                    # seed (7.8): q' = u + sigma*I2*w (no currents here)
  speed: 1.5                                  # chosen: the seed gives no speed bound for (7.8); the 13 km crossing plus detour fits in 15 h at 80 % of it
  max_turn_rate: 0.52                         # seed 7.2.1 value; unused by the single integrator
  noise_sigma: 0.1                            # chosen: seed (7.8) gives no sigma; 0.1 km/sqrt(h) spreads an agent by sigma*sqrt(15 h) = 0.39 km, under one cell
  comm_radius: 2.0                            # chosen: as ch7_obstacles (3.5 cells; connected blobs, d << N when spread)
  kde_bandwidth: 0.6                          # chosen: about one grid cell (0.571 km); Silverman's rule gives 0.4-0.6 km for sigma = 1-1.4 km, N = 500
  lookahead: 0.05                             # chosen: delta t of (5.1) = one tick (3 min)
initial:                                      # seed Fig 7.8(a); numbers chosen: a blob on the left
  gmm: [{weight: 1.0, mean: [3.5, 9.0], cov: [[0.8, 0.0], [0.0, 0.8]]}]   # chosen: one Gaussian at (3.5, 9) km, sigma 0.89 km
goal:                                         # seed Fig 7.8(b); numbers chosen: a blob on the right, 13.2 km from g0, past the right-most obstacle
  gmm: [{weight: 1.0, mean: [16.5, 7.0], cov: [[1.0, 0.0], [0.0, 1.0]]}]   # chosen: one Gaussian at (16.5, 7) km, sigma 1 km
objective:
  type: navigation                            # seed 7.2.2: "the objective function (7.3) is used"
  weights: {kl: 20.0, obstacle: 0.1, energy: 1.0}   # seed 7.2.1 weights w_d = 20, w_r = 0.1, w_e = 1 (7.2.2 reuses (7.3))
  obstacle: {eta: 1.0, rho0: 1.0}             # chosen (seed gives no eta, rho0 for (5.3)): felt within 1 km
control:
  rho0: 1.0                                   # chosen: agents feel obstacles within 1 km
planner:
  method: indirect                            # seed 7.2.3, Table 7.1: indirect DOC (best J, 67.16); --method direct gives Figs 7.11-7.12
  components: 6                               # seed 7.2.1: z = 6 for --method direct
  basis: 8                                    # chosen: 8 x 8 hat functions (2.9 x 2.3 km spacing) resolve the corridors
  max_iter: 200                               # chosen: iteration cap
sim: {mode: lockstep, stale_timeout: 60.0}    # chosen: deterministic lockstep; 60 s wall before an agent is stale (at full scale a host of 25 robots took > 10 s per tick on 2 loaded cores and its robots were dropped)
seed: 1                                       # chosen: RNG seed for sampling g0 and the noise
