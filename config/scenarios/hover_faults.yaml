# The hover of hover.yaml cut to 52 s for the fault campaign (docs/reliability.md): the faults of
# config/faults/ start at 20 s and end by 40 s; 5 s after and the 10 s recovery horizon fit.
name: hover_faults
kind: closed_loop
duration_s: 52
seed: 1
vehicle: ../vehicles/x_flyer.yaml
sensors: ../sensors/book.yaml
initial_position_m: [0.0, 0.0, 0.0]   # resting on the floor
initial_yaw_deg: 0.0
setpoints:
  - {t_s: 0.0, position_m: [0.0, 0.0, 1.5], yaw_deg: 0.0}
wind: []
# Indoor air and rotor wash: a Gauss-Markov force on the airframe per axis of W, 0.15 N (1.1% of
# the weight) horizontally, 0.06 N vertically, 2 s correlation time, so seeds differ as the book's
# flights did.
turbulence: {force_std_N: [0.15, 0.15, 0.06], time_constant_s: 2.0}
