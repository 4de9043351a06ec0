# The README's controller walk-through (step 4): case A, unforced, at 11 m/s, where the blade
# flutters into a limit cycle; the rig in lockstep, so every state waits for its answer and the
# run is the same on any machine; 12 s of sim time, as fast as the answers come, recorded.
/**:
  ros__parameters:
    case: A
    airspeed_mps: 11.0
    theta0_deg: 0.0
    theta_s_deg: 0.0
    freq_hz: 0.0
    initial.phi_rad: 0.1
    initial.phi_dot_radps: 0.0
    rig.lockstep: true
    rig.real_time_factor: 0.0
    rig.duration_s: 12.0
    rig.record: true
    rig.bag_name: loop
