# §7.1.6's first experiment (Fig. 7.9): "tilting movements of the helicopter were generated
# manually", and the Euler angles the stereo VO estimates are compared with the IMU's. Here the
# vehicle is held 0.5 m above the take-off point and tilted (roll +-10 deg, pitch +-8 deg,
# config/tracks/tilt_manual.tum) as on a test stand: a kinematic replay, no controller; the
# book's sensors measure it. `quadvio sim --scenario tilt_vo --estimator kalman --out DIR` writes
# frames.csv with the VO's, the attitude sensor's and the true angles (scripts/book-figures).
name: tilt_vo
kind: replay
duration_s: 44
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
trajectory: ../tracks/tilt_manual.tum
knot_spacing_s: 0.05
start_at_origin: true
T_Btraj_B: [1, 0, 0, 0,
            0, 1, 0, 0,
            0, 0, 1, 0,
            0, 0, 0, 1]
