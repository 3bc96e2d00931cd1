# Seed ch. 8.3, first example, Figs 8.2-8.7, Table 8.1: N = 100 unicycle sensors in an obstacle-free
# 16 x 16 km ROI maximise the probability of track detection P_s (8.14) with k = 2 over 15 h, cost
# (8.15) with the sensing term entering as -w_s*P_s (README, the choices table: Table 8.1's J is negative).
# The initial sensor density is only in Fig 8.2(a): chosen below. The sensor range r is not in the
# seed: 0.55 km is inferred (README, "The paper's tables": 100 uniform sensors then detect ~49 % of 3 km tracks with
# k = 2, consistent with Table 8.1's uniform 488/1000).
# Every number says where it comes from: "seed <section/figure/equation>" or "chosen: <reason>".
name: ch8_coverage
units: {length: km, time: h}                  # seed 8.3 states km and hr; weights assume them
workspace: {x: [0, 16], y: [0, 16]}           # seed 8.3: W = [0, L] x [0, L], L = 16 km
grid: {nx: 30, ny: 30}                        # seed 8.3: X = 900 collocation points = 30 x 30 (0.533 km cells)
time:
  horizon: 15.0                               # seed 8.3: T0 = 0, Tf = 15 hr
  plan_dt: 1.0                                # seed 8.3: delta t = 1 hr, K = 15
  control_dt: 0.000833333333333333            # seed 8.3: integration time step delta t = 3 s (= 1/1200 h)
  tick: 0.05                                  # chosen: 3 min of sim time per sim_clock tick (60 control steps)
agents:
  count: 100                                  # seed 8.3: N = 100 sensors
  model: unicycle                             # seed (8.16)
  speed: 0.5                                  # seed 8.3: constant v = 0.5 km/hr
  max_turn_rate: 0.52                         # seed 8.3: omega_max = 0.52 rad/s
  noise_sigma: 0.0                            # seed (8.16): deterministic unicycle
  comm_radius: 3.0                            # chosen: ~6 cells; 100 sensors spread over a few km stay connected, d << N
  kde_bandwidth: 0.6                          # chosen: about one grid cell; Silverman's 2-D rule sigma*N^(-1/6) = 0.5-0.65 km for sigma = 1-1.4 km, N = 100
  lookahead: 0.05                             # chosen: delta t of (5.1) = one tick (3 min)
initial:                                      # seed Fig 8.2(a) p0; numbers chosen: a compact deployment 2-3 km north-east of the target origins, so sensors must move onto the tracks
  gmm: [{weight: 1.0, mean: [5.5, 5.5], cov: [[1.0, 0.0], [0.0, 1.0]]}]   # chosen: one Gaussian at (5.5, 5.5) km, sigma 1 km
objective:
  type: coverage                              # seed (8.15)
  weights: {coverage: 1.0, obstacle: 0.0, energy: 0.1}   # seed 8.3: w_s = 1, w_r = 0 (no obstacles), w_e = 0.1
  coverage:
    k: 2                                      # seed 8.3: k = 2 detections per track
    sensor_range: 0.55                        # inferred, not in the seed (README, "The paper's tables"): r = 0.55 km
    target:                                   # seed (8.18): two Gaussians, Sigma = I2
      gmm:
        - {weight: 0.5, mean: [2.0, 2.0], cov: [[1.0, 0.0], [0.0, 1.0]]}   # seed (8.18): mu_1 = [2 2] km; weight 0.5 chosen: (8.18) sums two unit-mass Gaussians, halved to normalise
        - {weight: 0.5, mean: [3.0, 4.0], cov: [[1.0, 0.0], [0.0, 1.0]]}   # seed (8.18): mu_2 = [3 4] km; weight 0.5 as above
    heading: {intervals: [[0.0, 0.52]]}       # seed (8.19): f_theta = 1.92 = 1/0.52 rad^-1 on [0, 0.52] rad
    target_speed: 0.2                         # seed 8.3: v_T = 0.2 km/hr
    targets_mc: 1000                          # chosen: Table 8.1 counts detections out of what reads as 1000 tracks (DOC 998)
planner:
  method: direct                              # seed 8.3: GMM with z = 6 components (the direct method of 6.1)
  components: 6                               # seed 8.3: z = 6
  basis: 6                                    # chosen: 6 x 6 hat functions if run with --method indirect
  max_iter: 200                               # chosen: iteration cap
sim: {mode: lockstep, stale_timeout: 60.0}    # chosen: deterministic lockstep; 60 s wall before an agent is stale (at full scale a host of 25 robots took > 10 s per tick on 2 loaded cores and its robots were dropped)
seed: 1                                       # chosen: RNG seed for sampling p0 and the Monte Carlo tracks
