# The rig, a recorder of every topic and the flutter suppressor, as one unit:
#   blade-rig up examples/up.yaml        (Ctrl-C stops all three cleanly)
rig:
  params: {case: A, airspeed_mps: 11.0, theta0_deg: 0.0, theta_s_deg: 0.0, freq_hz: 0.0,
           initial.phi_dot_radps: 0.0, rig.lockstep: true, rig.qos: reliable}
record: {output: ../bags/up-example, topics: []}
controllers:
  - {kd: 0.0025, start_time_s: 4.0}
