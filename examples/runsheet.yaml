# A short wind-tunnel run sheet: case A at three airspeeds, the last with the flutter
# suppressor switched on at t = 4 s (lockstep). Run with: blade-rig runsheet examples/runsheet.yaml
output: ../bags/runsheet-example
real_time_factor: 0.0
defaults: {case: A, theta0_deg: 0.0, theta_s_deg: 0.0, freq_hz: 0.0, initial: {phi_dot_radps: 0.0}}
runs:
  - {name: u09, airspeed_mps: 9.0, dwell_s: 12.0}
  - {name: u11, airspeed_mps: 11.0, dwell_s: 12.0}
  - {name: u11-pd, airspeed_mps: 11.0, dwell_s: 12.0,
     controller: {kd: 0.0025, start_time_s: 4.0}}
