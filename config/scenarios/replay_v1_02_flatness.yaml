# The EuRoC V1_02_medium flight's positions only (the first 40 s of the shared recording's ground
# truth, its orientation ignored), flown with the attitude a quad-rotor needs for that path
# (attitude: flatness, docs/sim.md) and the yaw along the horizontal velocity, turning at
# most 60 deg/s. The same track as
# replay_v1_02, a physically consistent vehicle: the specific force stays along z_B.
name: replay_v1_02_flatness
kind: replay
duration_s: 40
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
trajectory: ../../../shared/data/euroc_v1_02_imu_gt/mav0/state_groundtruth_estimate0/data.csv
knot_spacing_s: 0.05
start_at_origin: true
attitude: flatness
yaw: {rule: velocity, yaw_deg: 0.0, min_speed_m_s: 0.3, max_rate_deg_s: 60.0}
smoothing_s: 0.0
time_scale: 1.0
