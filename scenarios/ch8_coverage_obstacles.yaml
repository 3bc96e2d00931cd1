# Seed ch. 8.3, second example, Figs 8.8-8.15, Table 8.2: N = 250 unicycle sensors in a 16 x 16 km
# ROI with obstacles maximise the probability of track detection P_s (8.14) with k = 3 over 15 h,
# cost (8.15) with the sensing term entering as -w_s*P_s (README, the choices table: Table 8.2's DOC J is negative).
# The obstacles and the initial sensor density are only in Fig 8.8 ("obstacle-populated workspace",
# "solid black"): chosen below, around the region the target tracks cross (origins near (10-12.5,
# 6-9) km, headings NNE and NW, 3 km long), so the sensors must go round them and cannot sit on them.
# The sensor range r is not in the seed: 0.55 km as in ch8_coverage.yaml (README, "The paper's tables": inferred).
# Every number says where it comes from: "seed <section/figure/equation>" or "chosen: <reason>".
name: ch8_coverage_obstacles
units: {length: km, time: h}                  # seed 8.3 states km and hr; weights assume them
workspace: {x: [0, 16], y: [0, 16]}           # seed 8.3: W = [0, L] x [0, L], L = 16 km
grid: {nx: 30, ny: 30}                        # seed 8.3: X = 900 collocation points = 30 x 30 (0.533 km cells)
time:
  horizon: 15.0                               # seed 8.3: T0 = 0, Tf = 15 hr
  plan_dt: 1.0                                # seed 8.3: delta t = 1 hr, K = 15
  control_dt: 0.000833333333333333            # seed 8.3: integration time step delta t = 3 s (= 1/1200 h)
  tick: 0.05                                  # chosen: 3 min of sim time per sim_clock tick (60 control steps)
obstacles:                                    # seed Fig 8.8 (solid black); number, shapes and sizes chosen:
  - {type: polygon, points: [[6.5, 7.0], [7.5, 7.0], [7.5, 11.0], [6.5, 11.0]]}     # chosen: a wall west of the target origins, where the NW-bound tracks head
  - {type: circle, center: [11.5, 11.5], radius: 1.0}                             # chosen: on the NNE-bound tracks, where sensors cannot sit
  - {type: polygon, points: [[9.0, 2.5], [11.5, 2.5], [11.5, 3.5], [9.0, 3.5]]}     # chosen: a bar south of the target origins
agents:
  count: 250                                  # seed 8.3: N = 250 sensors
  model: unicycle                             # seed (8.16)
  speed: 0.5                                  # seed 8.3 (first example, "nonlinear unicycle kinematics in (8.16)" reused): v = 0.5 km/hr
  max_turn_rate: 0.52                         # seed 8.3: omega_max = 0.52 rad/s
  noise_sigma: 0.0                            # seed (8.16): deterministic unicycle
  comm_radius: 2.5                            # chosen: ~5 cells; 250 sensors over a few km stay connected, d << N
  kde_bandwidth: 0.55                         # chosen: about one grid cell; Silverman's 2-D rule sigma*N^(-1/6) = 0.4-0.56 km for sigma = 1-1.4 km, N = 250
  lookahead: 0.05                             # chosen: delta t of (5.1) = one tick (3 min)
initial:                                      # seed Fig 8.8(a) p0, a picture only; numbers chosen within reach of the tracks, as the seed's sgd row implies (its sgd sensors, driving to the static optimum, saw 847 tracks, twice its statics): 2.2-5.2 km from the target-origin means (4.5-10.3 h at v); README Table 8.2 gives the runs with the earlier choice (5, 5.5), 5.0-7.8 km away
  gmm: [{weight: 1.0, mean: [8.0, 5.0], cov: [[1.0, 0.0], [0.0, 1.0]]}]   # chosen: one Gaussian at (8, 5) km, sigma 1 km, south of the target origins, east of the wall, 1.8 km from the bar
objective:
  type: coverage                              # seed (8.15)
  weights: {coverage: 1.0, obstacle: 0.02, energy: 0.1}   # seed 8.3: w_s = 1, w_r = 0.02, w_e = 0.1
  obstacle: {eta: 1.0, rho0: 1.0}             # chosen (seed gives no eta, rho0 for (5.3)): felt within 1 km, ~2 cells
  coverage:
    k: 3                                      # seed 8.3: k = 3 detections per track
    sensor_range: 0.55                        # inferred, not in the seed (README, "The paper's tables"): r = 0.55 km, as ch8_coverage (Table 8.2's uniform row alone would imply r ~ 0.34 km)
    target:                                   # seed (8.20)
      gmm:
        - {weight: 0.2, mean: [10.0, 6.0], cov: [[1.0, 0.0], [0.0, 1.0]]}    # seed (8.20): w_1 = 0.2, mu_1 = [10 6] km, Sigma_1 = I2
        - {weight: 0.2, mean: [10.0, 9.0], cov: [[1.5, 0.0], [0.0, 1.5]]}    # seed (8.20): w_2 = 0.2, mu_2 = [10 9] km, Sigma_2 = 1.5 I2
        - {weight: 0.6, mean: [12.5, 7.5], cov: [[3.0, 0.0], [0.0, 3.0]]}    # seed (8.20): w_3 = 0.6, mu_3 = [12.5 7.5] km, Sigma_3 = 3 I2
    heading: {intervals: [[0.70, 1.43], [2.18, 2.53]]}   # seed (8.21): uniform on [0.70, 1.43] U [2.18, 2.53] rad (its printed 1.43 rad^-1 does not normalise; coverage.py uses 1/1.08)
    target_speed: 0.2                         # seed 8.3: "as in the first example", v_T = 0.2 km/hr
    targets_mc: 1000                          # chosen: Table 8.2 counts detections out of what reads as 1000 tracks (DOC 933)
control:
  rho0: 1.0                                   # chosen: agents feel obstacles within 1 km, about twice the KDE bandwidth
baselines:
  grid_components: 17                         # seed 8.3: the grid formation has z = 17 components (those overlapping the obstacles removed)
  random_components: 20                       # seed 8.3: the random deployment uses z = 20 components at least r from the obstacles
planner:
  method: indirect                            # chosen: the seed's direct method (z = 6 GMM) found no iterate within the speed bound after its first here (measured with the earlier p0 at (5, 5.5): J -0.10, sensors left at p0, 817 s; indirect: J -4.37 in 145 s). --method direct runs the seed's method
  components: 6                               # seed 8.3: z = 6 for --method direct
  basis: 6                                    # chosen: 6 x 6 hat functions (3.2 km spacing), measured above
  max_iter: 200                               # chosen: iteration cap
sim: {mode: lockstep, stale_timeout: 60.0}    # chosen: deterministic lockstep; 60 s wall before an agent is stale (at full scale a host of 25 robots took > 10 s per tick on 2 loaded cores and its robots were dropped)
seed: 1                                       # chosen: RNG seed for sampling p0 and the Monte Carlo tracks
