task: G1-Stones-Baseline
device: auto
seed: 42
log_root: /root/runs/baseline_stones
run_name: ''
resume: null
init_checkpoint: /root/runs/baseline_flat/baseline_flat/2026-12-14_00-33-14
max_time_s: 395.0
env:
  num_envs: 4096
  seed: 42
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
    - 0.0
    - 0.0
    - 1.0
    - 0.0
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
    - -0.0
    - 0.0
    standing_fraction: 0.02
    resample_s: 0.0
  reference: null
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
      enable_noise: false
  rewards:
    track_lin_vel_xy:
      func: track_lin_vel_xy_exp
      params:
        std: 0.5
      weight: 1.0
    track_ang_vel_z:
      func: track_ang_vel_z_exp
      params:
        std: 0.5
      weight: 0.5
    alive:
      func: alive
      params: {}
      weight: 0.15
    lin_vel_z:
      func: lin_vel_z_l2
      params: {}
      weight: -2.0
    ang_vel_xy:
      func: ang_vel_xy_l2
      params: {}
      weight: -0.05
    joint_vel:
      func: joint_vel_l2
      params: {}
      weight: -0.001
    joint_acc:
      func: joint_acc_l2
      params: {}
      weight: -2.5e-07
    action_rate:
      func: action_rate_l2
      params: {}
      weight: -0.05
    joint_limits:
      func: joint_pos_limits
      params: {}
      weight: -5.0
    energy:
      func: energy
      params: {}
      weight: -2.0e-05
    arm_deviation:
      func: joint_deviation_l1
      params:
        joints:
        - .*_shoulder_.*_joint
        - .*_elbow_joint
      weight: -0.1
    waist_deviation:
      func: joint_deviation_l1
      params:
        joints:
        - waist_yaw_joint
      weight: -1.0
    hip_deviation:
      func: joint_deviation_l1
      params:
        joints:
        - .*_hip_roll_joint
        - .*_hip_yaw_joint
      weight: -1.0
    flat_orientation:
      func: flat_orientation_l2
      params: {}
      weight: -5.0
    base_height:
      func: base_height_l2
      params:
        target: 0.78
      weight: -10.0
    gait:
      func: gait_phase_contact
      params:
        period: 0.8
        offsets:
        - 0.0
        - 0.5
      weight: 0.5
    feet_slide:
      func: feet_slide
      params: {}
      weight: -0.2
    feet_clearance:
      func: feet_clearance
      params: {}
      weight: 1.0
    undesired_contacts:
      func: undesired_contacts
      params: {}
      weight: -1.0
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
  curriculum: {}
  capture_graphs: true
  masked_resets: null
  episode_log_every: 24
  compile_resets: false
  compile_reference: null
agent:
  runner: ppo
  max_iterations: 16000
  num_steps_per_env: 24
  save_interval: 50
  experiment_name: baseline_stones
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
    freeze_normalizer: false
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
    clip_param: 0.2
    gamma: 0.99
    lam: 0.95
    value_loss_coef: 1.0
    entropy_coef: 0.008
    learning_rate: 0.001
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
