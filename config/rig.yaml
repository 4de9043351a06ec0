# blade_rig_sim parameters (ROS 2 parameters-file format).
# Model keys are documented in blade_rig_sim/params.py (PARAMETERS) and in the README;
# keys under `rig.` configure the ROS node. Floats must be written with a decimal point.
# Default run: the paper's forced case C of Figs. 10-12 (U = 12 m/s, θ0 = 1°, θs = 1.5°, 11 Hz).
/**:
  ros__parameters:
    case: "C"                 # A: freeplay + linear aero, B: spring + ONERA, C: both
    forcing: "inertial"       # D1: inertial | spring | aero
    n_strips: 4
    airspeed_mps: 12.0
    theta0_deg: 1.0
    theta_s_deg: 1.5
    freq_hz: 11.0
    dt_s: 0.001
    initial:
      beta_rad: 0.0
      beta_dot_radps: 0.0
      phi_rad: 0.1
      phi_dot_radps: -5.0
    divergence:
      phi_max_rad: 1.5707963267948966
      beta_max_rad: 0.7853981633974483
    structure:                # Table 1
      radius_m: 0.5
      chord_m: 0.1
      omega_beta_hz: 15.0
      omega_phi_hz: 30.0
      lock_number: 1.588
      y_am_m: 0.005
      y_ac_m: -0.005
      I_beta: 0.003757
      I_y: 5.6355e-05
      I_f: 9.39e-06
    freeplay:                 # §5.1
      phi_a_deg: 1.0
      phi_c_deg: 0.0
      preload_moment: 0.0
    airfoil:                  # Table 2; b1, b2 per decision D4
      a0l: 5.73
      a0m: 0.0
      b1: -0.0251474
      b2: 0.00539308
    onera:                    # §4 (D6)
      s_l: 5.156620156177409
      kv_l: 1.5707963267948966
      lambda_l: 0.17
      alpha_l: 0.53
      sigma_l: 5.73
      s_m: -0.7853981633974483
      kv_m: -0.5890486225480862
      lambda_m: 0.17
      alpha_m: 0.53
      sigma_m: -0.7853981633974483
      sqrt_r0: 0.2
      r2: 0.1
      a0: 0.25
      a2: 0.1
      e2: -0.6
