task: G1-Stones-Finetune
device: auto
seed: 4
log_root: /root/runs/fixed_T_slow_ramp
run_name: ''
resume: null
init_checkpoint: /root/slow_ramp/finetune_init.pt
max_time_s: 470.0
env:
  num_envs: 4096
  seed: 4
  episode_length_s: 40.0
  sim:
    timestep: 0.005
    decimation: 4
    solver_iterations: 5
    ls_iterations: 10
    cone: pyramidal
    nconmax: 48
    njmax: 192
    max_abs_qvel: 1000.0
    use_cuda_graph: true
    per_world_fields:
    - geom_size
    - geom_rbound
    - geom_aabb
    - geom_friction
    - body_mass
    - body_ipos
    - body_inertia
    - body_subtreemass
  robot:
    visual_meshes: false
    pelvis_height: 0.785
    armature: 0.01
    arm_effort_limit: 25.0
    foot_friction: 1.0
    sole_capsules_per_foot: 3
    mjcf_path: null
  terrain:
    num_stones: 20
    stone_length: 0.3
    stone_length_hard: null
    stone_width: 0.75
    stone_thickness: 0.15
    start_platform_length: 1.0
    end_platform_length: 2.0
    platform_width: 0.75
    spawn_offset: 0.15
    num_end_footholds: 6
    end_foothold_spacing: 0.3
    goal_distance: 1.2
    floor_clearance: 1.0
    type_proportions:
    - 0.1
    - 0.1
    - 0.4
    - 0.4
    - 0.0
    flat_ground: false
    num_levels: 10
    max_level: 9
    init_level: 0
    promote_after: 3
    spacing_min: 0.3
    spacing_range: 0.4
    height_step_range: 0.2
    stair_tread_min: 0.2
    stair_tread_max: 0.3
    stair_riser_range: 0.2
    stair_dims_per_step: false
    friction:
    - 1.0
    - 0.005
    - 0.0001
    condim: 3
    contype: 1
    conaffinity: 1
    floor_half_extent: 0.0
    height_scan:
      num_x: 11
      num_y: 11
      resolution: 0.1
      offset: -0.5
      clip: 1.0
      floor_z: 0.0
  levels:
    mode: curriculum
    random_weights: null
    fixed_level: 0
    fixed_difficulty: null
  actions:
    scale: 0.25
    clip: 100.0
  commands:
    lin_vel_x:
    - 0.6
    - 0.6
    lin_vel_y:
    - 0.0
    - 0.0
    ang_vel_z:
    - 0.0
    - 0.0
    standing_fraction: 0.02
    resample_s: 0.0
  reference:
    z0: 0.72
    g: 9.81
    eps: 0.6
    E_star: 0.6
    t_min: 0.2
    t_max: 0.5
    unreachable_step_time: null
    T_init: 0.4
    step_width: 0.25
    lateral_clamp:
    - 0.15
    - 0.4
    swing_clearance: 0.2
    u_max: 1.0
    standing_fraction: 0.02
    fixed_step_time: 0.4
    zero_momentum_shaping: false
    command_vx: 0.6
    command_vy: 0.0
    yaw_rate_clip: 0.5
    upper_body_default:
    - 0.0
    - 0.07
    - 0.24
    - 0.0
    - 1.39
    - 0.07
    - -0.24
    - 0.0
    - 1.39
    arm_amplitude_per_vx:
    - 0.0
    - 0.16
    - 0.0
    - 0.0
    - 0.1
    arm_phase_offset:
    - 3.141592653589793
    - 1.5707963267948966
    - 1.5707963267948966
    - 0.0
    - 1.5707963267948966
    min_run: 0.05
    lip_height_bounds:
    - 0.36
    - 1.08
    stance_index_rule: nearest
  observations:
    policy:
      terms:
        base_ang_vel:
          func: base_ang_vel
          params: {}
          scale: 1.0
          noise: 0.2
          clip: null
        projected_gravity:
          func: projected_gravity
          params: {}
          scale: 1.0
          noise: 0.05
          clip: null
        velocity_command:
          func: velocity_command
          params: {}
          scale: 2.0
          noise: 0.0
          clip: null
        joint_pos:
          func: joint_pos_rel
          params: {}
          scale: 1.0
          noise: 0.01
          clip: null
        joint_vel:
          func: joint_vel
          params: {}
          scale: 0.05
          noise: 1.5
          clip: null
        last_action:
          func: last_action
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        height_scan:
          func: height_scan
          params: {}
          scale: 1.0
          noise: 0.1
          clip: 1.0
      enable_noise: true
    teacher:
      terms:
        base_ang_vel:
          func: base_ang_vel
          params: {}
          scale: 1.0
          noise: 0.2
          clip: null
        projected_gravity:
          func: projected_gravity
          params: {}
          scale: 1.0
          noise: 0.05
          clip: null
        velocity_command:
          func: velocity_command
          params: {}
          scale: 2.0
          noise: 0.0
          clip: null
        joint_pos:
          func: joint_pos_rel
          params: {}
          scale: 1.0
          noise: 0.01
          clip: null
        joint_vel:
          func: joint_vel
          params: {}
          scale: 0.05
          noise: 1.5
          clip: null
        last_action:
          func: last_action
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        phase:
          func: reference_phase
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        stone_deltas:
          func: reference_stone_deltas
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        height_scan:
          func: height_scan
          params: {}
          scale: 1.0
          noise: 0.1
          clip: 1.0
      enable_noise: false
    critic:
      terms:
        base_ang_vel:
          func: base_ang_vel
          params: {}
          scale: 1.0
          noise: 0.2
          clip: null
        projected_gravity:
          func: projected_gravity
          params: {}
          scale: 1.0
          noise: 0.05
          clip: null
        velocity_command:
          func: velocity_command
          params: {}
          scale: 2.0
          noise: 0.0
          clip: null
        joint_pos:
          func: joint_pos_rel
          params: {}
          scale: 1.0
          noise: 0.01
          clip: null
        joint_vel:
          func: joint_vel
          params: {}
          scale: 0.05
          noise: 1.5
          clip: null
        last_action:
          func: last_action
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        phase:
          func: reference_phase
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        stone_deltas:
          func: reference_stone_deltas
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        height_scan:
          func: height_scan
          params: {}
          scale: 1.0
          noise: 0.1
          clip: 1.0
        base_lin_vel:
          func: base_lin_vel
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        foot_contacts:
          func: foot_contacts
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        foot_lin_vel:
          func: foot_lin_vel
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
        outputs:
          func: reference_outputs
          params: {}
          scale: 1.0
          noise: 0.0
          clip: null
      enable_noise: false
  rewards:
    clf:
      func: clf_tracking
      params: {}
      weight: 10.0
    clf_decrease:
      func: clf_decrease
      params: {}
      weight: -2.0
    holonomic:
      func: holonomic_stance_position
      params:
        sigma: 0.05
      weight: 4.0
    holonomic_velocity:
      func: holonomic_stance_velocity
      params:
        sigma: 0.1
      weight: 2.0
    torques:
      func: joint_torques_l2
      params: {}
      weight: -1.0e-05
    joint_limits:
      func: joint_pos_limits
      params:
        soft_ratio: 0.9
      weight: -1.0
    action_rate:
      func: action_rate_l2
      params: {}
      weight: -0.01
  terminations:
    course_completed:
      func: course_completed
      params: {}
      time_out: true
    off_course_lateral:
      func: off_course_lateral
      params: {}
      time_out: false
    com_below_feet:
      func: com_below_feet
      params: {}
      time_out: false
    fell_off_course:
      func: fell_off_course
      params: {}
      time_out: false
    stalled:
      func: stalled
      params: {}
      time_out: false
    torso_contact:
      func: torso_contact
      params: {}
      time_out: false
  events:
    foot_friction:
      func: randomize_foot_friction
      params: {}
      mode: startup
      interval_range_s:
      - 10.0
      - 15.0
    pelvis_mass:
      func: randomize_pelvis_mass
      params: {}
      mode: startup
      interval_range_s:
      - 10.0
      - 15.0
    pelvis_com:
      func: randomize_pelvis_com
      params: {}
      mode: startup
      interval_range_s:
      - 10.0
      - 15.0
    torso_mass:
      func: add_torso_mass
      params: {}
      mode: startup
      interval_range_s:
      - 10.0
      - 15.0
    push:
      func: push_by_velocity
      params: {}
      mode: interval
      interval_range_s:
      - 10.0
      - 15.0
  curriculum:
    policy_noise:
      func: observation_noise_ramp
      params:
        group: policy
        ramp_steps: 72000
  capture_graphs: true
  masked_resets: null
  episode_log_every: 24
  compile_resets: false
  compile_reference: null
agent:
  runner: ppo
  max_iterations: 100000
  num_steps_per_env: 24
  save_interval: 50
  experiment_name: finetune
  obs_groups:
    actor:
    - policy
    critic:
    - critic
  actor:
    hidden_dims:
    - 512
    - 256
    - 128
    activation: elu
    obs_normalization: true
    freeze_normalizer: true
    init_std: 1.0
  critic:
    hidden_dims:
    - 512
    - 256
    - 128
    activation: elu
    obs_normalization: true
    freeze_normalizer: false
    init_std: null
  ppo:
    num_learning_epochs: 5
    num_mini_batches: 4
    clip_param: 0.1
    gamma: 0.99
    lam: 0.95
    value_loss_coef: 1.0
    entropy_coef: 0.003
    learning_rate: 0.0001
    max_grad_norm: 1.0
    use_clipped_value_loss: true
    schedule: adaptive
    desired_kl: 0.01
  distillation:
    num_learning_epochs: 10
    gradient_length: 2
    learning_rate: 0.0005
    max_grad_norm: 2.0
    loss_type: huber
  torch_compile_mode: null
  init_at_random_ep_len: false
  tf32_matmul: true
  graphed_update: null
  graphed_act: null
