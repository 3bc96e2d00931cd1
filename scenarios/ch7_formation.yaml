# Seed ch. 7.2.1 (end), Figs 7.5-7.6, eqs (7.6)-(7.7): the ch. 7.2.1 problem with z = 3 mixture
# components held in an equilateral triangle of edge a = 2 km by the formation penalty S (7.6),
# solved with the direct method ("the same numerical method as described above", SQP on GMMs).
# Initial and target densities are only in Fig 7.5; the seed reuses the 7.2.1 setting, so the
# workspace, agents, obstacles and weights are those of ch7_obstacles.yaml, and the densities are
# chosen: a single blob on the left, a target of three blobs on the vertices of the triangle on the
# right, with the round obstacle between them.
# Every number says where it comes from: "seed <section/figure/equation>" or "chosen: <reason>".
name: ch7_formation
units: {length: km, time: h}                  # seed 7.2.1 states km and hr; weights assume them
workspace: {x: [0, 15], y: [0, 15]}           # seed 7.2.1: L = 15 km (same setting)
grid: {nx: 30, ny: 30}                        # seed 7.2.1: X = 900 = 30 x 30 collocation points
time:
  horizon: 22.0                               # seed 7.2.1: (0, 22] hr; Fig 7.6 plots t = 0, 8, 15, 21 within it
  plan_dt: 1.0                                # seed 7.2.1: delta t = 1 hr, K = 22
  control_dt: 0.000833333333333333            # seed 7.2.1: integration step delta t = 3 s (= 1/1200 h)
  tick: 0.05                                  # chosen: 3 min of sim time per sim_clock tick (60 control steps)
obstacles:                                    # seed: "while avoiding obstacles"; chosen: those of ch7_obstacles.yaml (Fig 7.1)
  - {type: circle, center: [7.75, 7.75], radius: 1.2}                          # chosen: as ch7_obstacles; on the straight path, the triangle must go round it
  - {type: polygon, points: [[2.5, 9.5], [5.0, 9.5], [5.0, 11.0], [2.5, 11.0]]}  # chosen: as ch7_obstacles
  - {type: polygon, points: [[9.5, 2.5], [11.0, 2.5], [11.0, 5.0], [9.5, 5.0]]}  # chosen: as ch7_obstacles
agents:
  count: 500                                  # seed 7.2.1: N = 500
  model: unicycle                             # seed (7.1)
  speed: 0.7                                  # seed 7.2.1: 0.7 km/hr
  max_turn_rate: 0.52                         # seed 7.2.1: omega_max = 0.52 rad/s
  noise_sigma: 0.0                            # seed (7.1): deterministic unicycle
  comm_radius: 2.0                            # chosen: as ch7_obstacles (4 cells; covers a 2 km triangle edge, so the formation stays one gossip component)
  kde_bandwidth: 0.5                          # chosen: one grid cell, as ch7_obstacles; resolves blobs of sigma 0.55 km
  lookahead: 0.05                             # chosen: delta t of (5.1) = one tick (3 min)
initial:                                      # seed Fig 7.5(a); numbers chosen: one blob on the left
  gmm: [{weight: 1.0, mean: [2.5, 7.5], cov: [[0.8, 0.0], [0.0, 0.8]]}]   # chosen: one Gaussian at (2.5, 7.5) km, sigma 0.89 km
goal:                                         # seed Fig 7.5(b); chosen: equal blobs (sigma 0.55 km) on an equilateral triangle of edge 2 km (circumradius 2/sqrt(3) = 1.1547) centred at (12.5, 7.5)
  gmm:
    - {weight: 0.333334, mean: [12.5, 8.654701], cov: [[0.3, 0.0], [0.0, 0.3]]}   # chosen: top vertex
    - {weight: 0.333333, mean: [11.5, 6.922650], cov: [[0.3, 0.0], [0.0, 0.3]]}   # chosen: lower-left vertex
    - {weight: 0.333333, mean: [13.5, 6.922650], cov: [[0.3, 0.0], [0.0, 0.3]]}   # chosen: lower-right vertex
objective:
  type: navigation                            # seed (7.7): KL + formation + obstacles + energy
  weights: {kl: 20.0, obstacle: 0.1, energy: 1.0, formation: 20.0}   # seed 7.2.1: w_D = 20, w_p = 0.1, w_e = 1; w_S chosen (seed gives none): = w_D, 1 km of edge error weighs like 1 bit of KL (measured: mean S 0.62 km/frame vs 1.44 with w_S = 5)
  obstacle: {eta: 1.0, rho0: 1.0}             # chosen (seed gives no eta, rho0 for (5.3)): as ch7_obstacles
  formation: {edge: 2.0}                      # seed 7.2.1 / (7.6): equilateral triangle, constant edge a = 2
control:
  rho0: 1.0                                   # chosen: agents feel obstacles within 1 km, twice the KDE bandwidth
planner:
  method: direct                              # seed 7.2.1: GMM + SQP; (7.6) acts on the GMM means, so direct only
  components: 3                               # seed 7.2.1: m = 3 mixture components (one per triangle vertex)
  max_iter: 200                               # chosen: iteration cap
sim: {mode: lockstep, stale_timeout: 60.0}    # chosen: deterministic lockstep; 60 s wall before an agent is stale (at full scale a host of 25 robots took > 10 s per tick on 2 loaded cores and its robots were dropped)
seed: 1                                       # chosen: RNG seed
