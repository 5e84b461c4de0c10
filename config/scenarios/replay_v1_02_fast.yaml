# The replay of the EuRoC V1_02_medium flight's motion (as replay_v1_02.yaml) played 1.5 times as
# fast (26 s cover the recording's 39 s): a second speed of the same real motion for the
# window-vs-batch study (issue 23, docs/results/window_vs_batch.md).
# Every estimator sees the very same data.
name: replay_v1_02_fast
kind: replay
duration_s: 26
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
trajectory: ../../../shared/data/euroc_v1_02_imu_gt/mav0/state_groundtruth_estimate0/data.csv
knot_spacing_s: 0.05
start_at_origin: true
# Our body (x forward, y left, z up) in EuRoC's IMU frame: z up along the accelerometer's gravity
# reading at rest (euroc_v1_01_micro, first sample), x forward along the cameras' optical axis
# (EuRoC's z) made level, y = z x x. So the replayed vehicle flies level when the MAV did.
T_Btraj_B: [0.376483, 0.014387, 0.926312, 0.0,
            0.005417, -0.999897, 0.013328, 0.0,
            0.926408, 0.000000, -0.376522, 0.0,
            0.0, 0.0, 0.0, 1.0]
time_scale: 1.5
