# Autopilot, propulsion and trim of the Aqua model: aqua_sim.sim.autopilot.load_sim_config() reads
# this file into SimConfig. SI units, named in each key (rad, s, N, m); vectors are per body axis
# (roll, pitch, yaw). Every key is required; unknown keys are refused.

control_period_max_s: 0.02    # the real autopilot runs at 50 Hz; 60 Hz is used at 30 fps
net_buoyancy_n: 0.5           # buoyancy minus weight after trim: slightly positive, as divers trim
feedforward_preview_s: 0.03   # torque feedforward uses the gesture's acceleration this far ahead,
                              # covering the time the flippers need to turn their thrust around

attitude:                     # cascaded quaternion PID (aqua_sim/sim/control.py); retuned with the
                              # hull's added inertia (docs/simulation.md)
  attitude_p_1_s: [10.0, 8.0, 6.0]      # body-rate setpoint per rad of attitude error
  rate_p_n_m_s: [2.4, 12.0, 8.0]        # torque per rad/s of rate error (~10-20 rad/s x inertia)
  rate_i_n_m: [1.0, 12.0, 10.0]         # torque per rad of integrated rate error
  rate_d_n_m_s2: [0.0, 0.0, 0.0]        # derivative on the measured rate (unused: drag damps)
  rate_limit_rad_s: [9.0, 4.0, 5.0]     # largest rate the outer loop asks for
  torque_limit_n_m: [15.0, 19.0, 17.0]  # below what the six flippers can give per axis
  integral_limit_n_m: [1.5, 4.0, 4.0]   # anti-windup clamp (roll: no overshoot after spins)

depth:                        # depth hold in segments without surge or heave
  p_n_m: 40.0
  i_n_m_s: 8.0
  d_n_s_m: 30.0
  force_limit_n: 15.0
  integral_limit_n: 5.0
  integral_band_m: 0.2        # integrate only this close to the target depth

flippers:                     # estimates, see README.md "Propulsion"
  max_thrust_n: 20.0          # mean thrust of one flipper at full amplitude (with added mass,
                              # what the paper's gesture durations need)
  max_amplitude_rad: 0.6      # flapping amplitude at full thrust (about 34 deg)
  flap_frequency_hz: 2.5
  hip_rate_rad_s: 30.0        # slew rate of the oscillation centre (thrust direction)
  thrust_time_constant_s: 0.04
  max_surge_n: 14.0           # "surge: 100" (about 1 m/s top speed)
  max_heave_n: 14.0           # "heave: 100"
