# The model-based flutter suppressor (LQR + Kalman, servo and delay in the design) free-running
# over DDS in real time, switched on at t = 4 s: case A at U = 11 and 14 m/s, with 0-3 ms of
# injected extra delay, and the default case-C run (a forced response with stall, not a flutter
# LCO: the design penalises commands 1000x more there, so that the servo stays linear; see the
# README). Run with:
#   blade-rig runsheet examples/suppressor.yaml
# then draw off / on / with delay:  blade-rig compare bags/suppressor/u14-* --mark 4 --out u14.png
output: ../bags/suppressor
real_time_factor: 0.0
defaults: {case: A, theta0_deg: 0.0, theta_s_deg: 0.0, freq_hz: 0.0, initial: {phi_dot_radps: 0.0}}
runs:
  - {name: u11-off, airspeed_mps: 11.0, dwell_s: 12.0}
  - {name: u11-on, airspeed_mps: 11.0, dwell_s: 12.0, free_running: true,
     controller: {type: suppressor, start_time_s: 4.0}}
  - {name: u11-d1, airspeed_mps: 11.0, dwell_s: 12.0, free_running: true,
     controller: {type: suppressor, start_time_s: 4.0, extra_delay_ms: 1}}
  - {name: u11-d2, airspeed_mps: 11.0, dwell_s: 12.0, free_running: true,
     controller: {type: suppressor, start_time_s: 4.0, extra_delay_ms: 2}}
  - {name: u11-d3, airspeed_mps: 11.0, dwell_s: 12.0, free_running: true,
     controller: {type: suppressor, start_time_s: 4.0, extra_delay_ms: 3}}
  - {name: u14-off, airspeed_mps: 14.0, dwell_s: 12.0}
  - {name: u14-on, airspeed_mps: 14.0, dwell_s: 12.0, free_running: true,
     controller: {type: suppressor, start_time_s: 4.0}}
  - {name: u14-d1, airspeed_mps: 14.0, dwell_s: 12.0, free_running: true,
     controller: {type: suppressor, start_time_s: 4.0, extra_delay_ms: 1}}
  - {name: u14-d2, airspeed_mps: 14.0, dwell_s: 12.0, free_running: true,
     controller: {type: suppressor, start_time_s: 4.0, extra_delay_ms: 2}}
  - {name: u14-d3, airspeed_mps: 14.0, dwell_s: 12.0, free_running: true,
     controller: {type: suppressor, start_time_s: 4.0, extra_delay_ms: 3}}
  - {name: c-off, case: C, airspeed_mps: 12.0, theta0_deg: 1.0, theta_s_deg: 1.5, freq_hz: 11.0,
     initial: {phi_dot_radps: -5.0}, dwell_s: 12.0}
  - {name: c-on, case: C, airspeed_mps: 12.0, theta0_deg: 1.0, theta_s_deg: 1.5, freq_hz: 11.0,
     initial: {phi_dot_radps: -5.0}, dwell_s: 12.0, free_running: true,
     controller: {type: suppressor, start_time_s: 4.0, command_weight: 1000.0}}
