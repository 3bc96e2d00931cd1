# Quickstart: a small navigation run that finishes in a few minutes on a laptop.
# Modelled on the seed's ch. 7 example (Figs 7.1-7.3), scaled down (all values "chosen" unless noted).
name: quickstart
units: {length: km, time: h}
workspace: {x: [0, 10], y: [0, 10]}          # chosen: 10 x 10 km, smaller than the seed's 15 x 15 km
grid: {nx: 24, ny: 24}                        # chosen: ~0.42 km cells, fast planning
time:
  horizon: 8.0                                # chosen: enough to cross the workspace at 1 km/h
  plan_dt: 0.5                                # chosen: K = 16 plan frames
  control_dt: 0.000833                        # seed 7.2.1: delta t = 3 s integration step
  tick: 0.05                                  # chosen: 3 min of sim time per sim_clock tick
obstacles:
  - {type: polygon, points: [[4.0, 3.5], [6.0, 3.5], [6.0, 6.5], [4.0, 6.5]]}   # chosen: a block mid-way
agents:
  count: 24                                   # issue 5: 20-30 agents
  model: unicycle                             # seed (7.1)
  speed: 1.0                                  # chosen (seed uses 0.7 km/h over 22 h)
  max_turn_rate: 0.52                         # seed 7.2.1: omega_max = 0.52 rad/s
  noise_sigma: 0.0
  comm_radius: 4.0                            # chosen: connected swarm at this density
  kde_bandwidth: 0.6                          # chosen: ~1.5 grid cells
  lookahead: 0.05                             # chosen: delta t of (5.1), one tick
initial:
  gmm: [{weight: 1.0, mean: [2.0, 2.0], cov: [[0.5, 0.0], [0.0, 0.5]]}]
goal:
  gmm: [{weight: 1.0, mean: [8.0, 8.0], cov: [[0.6, 0.0], [0.0, 0.6]]}]
objective:
  type: navigation
  weights: {kl: 20.0, obstacle: 0.1, energy: 1.0}   # seed 7.2.1: w_d = 20, w_r = 0.1, w_e = 1
  obstacle: {eta: 1.0, rho0: 0.5}             # chosen: influence within 0.5 km of the block
control:
  rho0: 0.6                                   # chosen: obstacle repulsion within 0.6 km
planner: {method: indirect, components: 4, basis: 6, max_iter: 150}
sim: {mode: lockstep, stale_timeout: 10.0}
seed: 7
