# §4.6: hover at 1.5 m with motors and ESCs that differ by 0.5-1.5 % (torque constants -1..+1 %,
# power-stage gains -1..+1.5 %: open-loop speeds 3 % apart), speed equalisation on: the ESC loop of
# §4.6 (armature-current PI inside a speed PI).
# Still air, so that what the attitude does comes from the motors alone. 20 s keeps the drifting
# uncompensated flight inside the room. motor_mismatch.yaml and motor_mismatch_esc.yaml differ only
# in their vehicle file, and those only in esc.speed_equalisation (tests/sim/test_motors.cpp).
name: motor_mismatch_esc
kind: closed_loop
duration_s: 20
seed: 1
vehicle: ../vehicles/x_flyer_mismatch_esc.yaml
sensors: ../sensors/book.yaml
initial_position_m: [0.0, 0.0, 0.0]   # resting on the floor
initial_yaw_deg: 0.0
setpoints:
  - {t_s: 0.0, position_m: [0.0, 0.0, 1.5], yaw_deg: 0.0}
wind: []
