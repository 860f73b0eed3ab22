name: circular-run
manoeuvre: circular
controller: smc-ss
trial: 1
seed: 0
terrain: grass
robot_url: sim://grass
pose_source: truth
estimator:
  kind: oracle
  source: simulator truth (not a real estimator)
package_version: 0.1.0
gains:
  lambda1: 4.0
  lambda2: 2.0
  k1: 5.5
  k2: 2.5
  gamma1: 0.5
  gamma2: 0.1
  x0_min_m: -0.15
  x0_max_m: 0.15
  x0_hat_m: 0.0
  x0_ref_m: 0.0
  delta_m: 0.05
  band: 0.25
  lambda3: 1.0
  v_eps_mps: 0.05
  authority_per_s: 2.0
  x0_robot_m: -0.135
  v_max_mps: 0.5
  w_max_radps: 0.3
config:
  name: circular-run
  manoeuvre:
    kind: circular
    duration_s: 10.0
    v0_mps: 0.2
    w0_radps: 0.2
    va_mps: 0.0
    wa_radps: 0.0
    freq_radps: 0.0
  initial_error:
    e_x_m: 0.3
    e_y_m: 0.1
    e_theta_rad: 0.0
  controller:
    kind: smc-ss
    gains:
      preset: ssmr
      lambda1: null
      lambda2: null
      k1: null
      k2: null
      gamma1: null
      gamma2: null
      x0_min_m: null
      x0_max_m: null
      delta_m: null
      band: null
    limits:
      v_max_mps: 0.5
      w_max_radps: 0.3
      v_cmd_max_mps: 0.7
      w_cmd_max_radps: 0.6
      approach:
        v_max_mps: 0.7
        decel_mps2: 0.15
    compensation:
      x0_m: null
      s_v_min: -0.5
      s_v_max: 0.8
      sigma_max_mps: 0.2
      slip_min_speed_mps: 0.05
    yaw_drift:
      rho_tau_s: 10.0
      rho_lowpass_s: 1.0
      rho_prior_radps: 0.05
      rho_min: 0.6
      rho_max: 1.6
      drift_tau_s: 1.0
      drift_max_mps: 0.1
    estimator:
      kind: oracle
      checkpoint: null
      fallback: true
      fallback_band:
      - 1.3
      - 2.0
      gps_band:
      - 0.1
      - 0.2
      gps_window_s: 4.0
  robot:
    url: sim://grass
    baudrate: 9600
    profile: pioneer-3at
    pose_source: truth
    settle_s: 2.0
    command_mode: vel
    imu: null
    gps: null
    terrain: null
  trial: 1
  seed: 0
  output_dir: /tmp/tmp0e6v6178
  realtime: false
  sweep: {}
start_time: '2026-12-18T19:06:08+00:00'
ended: completed
exit_code: 0
message: ''
rows: 101
end_time: '2026-12-18T19:06:08+00:00'
link_stats:
  backend: sim
  commands: 101
  model: physics
  terrain: grass
  seed: 0
  true_mu: 0.5867883147178315
  true_rolling_coeff: 0.09456776145227014
  shear_k_m: 0.006
  contact_len_m: 0.06
  slope_dir_rad: -0.008911465994402512
  mass_kg: 25.8
  yaw_inertia_kgm2: 1.39083715
