# synergy-elbow default configuration (SPEC §2-§5). Every key is documented here;
# the schema lives in src/synergy_elbow/plumbing/config.py (the shared models in
# plumbing/settings.py, each study's in studies/<study>/settings.py) and is checked at
# start-up.
# Regenerate after a schema change: python -m synergy_elbow.plumbing.config > config.yaml

# the one seed behind every random choice (0 to 2**32 - 1)
seed: 20230401
# input data
data:
  # synthetic: generate the embedded cohort; folder: read recordings laid out as <folder>/<protocol>/<subject>/<session>.<csv|bvh> (docs/importing.md)
  source: "synthetic"
  # recordings folder (source=folder); the synthetic cohort is written here
  folder: "results/data/raw"
  # protocols to process (SPEC §3)
  protocols: ["P1", "P2", "P3"]
  # parameters of the synthetic cohort
  synthetic:
    # able-bodied subjects per protocol (count)
    subjects: {"P1": 14, "P2": 6, "P3": 6}
    # transhumeral amputees per protocol (count), ids A01...
    amputees: {"P1": 0, "P2": 0, "P3": 1}
    # sampling rate of the recordings, Hz (SPEC §2)
    fs_hz: 120.0
    # rest recorded before the first cue and after the last movement, s
    rest_padding_s: 1.0
    # population mean stature, m
    stature_mean_m: 1.72
    # population SD of stature (mixed sexes), m
    stature_sd_m: 0.09
    # stature clipped to this range, m
    stature_range_m: [1.5, 1.95]
    # upper arm length / stature (Winter 2009)
    upper_arm_fraction: 0.186
    # forearm length / stature (Winter 2009)
    forearm_fraction: 0.146
    # hand length / stature (Winter 2009)
    hand_fraction: 0.108
    # individual scatter of each segment fraction, coefficient of variation (-)
    segment_cv: 0.04
    # glenohumeral centre in the thorax frame (origin at the sternal notch) / stature (-)
    shoulder_fraction: [-0.02, -0.025, 0.115]
    # trunk-lean pivot (hip) below the thorax origin / stature (-)
    hip_below_shoulder_fraction: 0.29
    # per-subject mean reaction time range, s
    reaction_time_s: [0.25, 0.4]
    # trial-to-trial SD of the reaction time, s
    reaction_time_sd_s: 0.05
    # Fitts intercept of the reach duration, s
    fitts_a_s: 0.25
    # Fitts slope of the reach duration, s/bit
    fitts_b_s_per_bit: 0.17
    # effective target width in Fitts' index, m
    target_width_m: 0.03
    # per-subject log-SD of the duration scale (-)
    speed_factor_sd: 0.22
    # trial-to-trial coefficient of variation of durations (-)
    duration_cv: 0.05
    # return duration / outward duration (-)
    return_duration_ratio: 1.05
    # per-subject mean hold (touch) time at the target, s
    hold_s: [0.15, 0.35]
    # trial-to-trial coefficient of variation of the hold (-)
    hold_cv: 0.2
    # population mean skew of every stroke's speed profile, the time warp tau + skew tau (1 - tau) of the minimum-jerk progress (0: symmetric; + peak earlier, longer deceleration) (-)
    speed_skew_mean: 0.3
    # between-subject SD of the speed-profile skew (-)
    speed_skew_subject_sd: 0.2
    # trial-to-trial SD of the speed-profile skew (-)
    speed_skew_trial_sd: 0.15
    # population mean share of minimum snap blended into the minimum-jerk progress (0: minimum jerk; 1: minimum snap, a sharper peak; negative: flatter), kept within -4/3..1 where the speed stays single-peaked (-)
    speed_peakedness_mean: 0.1
    # between-subject SD of the speed-profile peakedness (-)
    speed_peakedness_subject_sd: 0.5
    # trial-to-trial SD of the speed-profile peakedness (-)
    speed_peakedness_trial_sd: 0.4
    # how far a stroke's shape keeps the peak speed of the planned minimum-jerk stroke: its duration is scaled by (its peak / minimum jerk's peak) to this power (1: the peak speed stays, the duration changes; 0: the duration stays) (-)
    speed_shape_keeps_peak: 1.0
    # per-subject lateral path-curvature bias, SD as a fraction of the movement distance (-)
    curvature_bias_sd: 0.03
    # trial-to-trial curvature SD, fraction of distance
    curvature_trial_sd: 0.03
    # per-subject mean lift of the hand off the table in P1, fraction of distance (-)
    table_lift_fraction: [0.05, 0.3]
    # trial-to-trial coefficient of variation of the P1 table lift (-)
    table_lift_cv: 0.2
    # population mean miss of the outward reach's primary sub-movement along the path, fraction of the distance (+ short of the target), taken up by a corrective sub-movement that ends with the reach (0 with the SDs 0: one stroke) (-)
    correction_undershoot_mean: 0.05
    # trial-to-trial SD of the primary sub-movement's miss along the path, fraction (-)
    correction_undershoot_sd: 0.035
    # trial-to-trial SD of the primary sub-movement's miss across the path (sideways; and vertically, except on the P1 table), fraction of the distance (-)
    correction_lateral_sd: 0.03
    # duration of the corrective sub-movement / duration of the reach (-)
    correction_duration_fraction: 0.35
    # trial-to-trial fingertip endpoint SD per axis, m
    endpoint_sd_m: 0.006
    # trial-to-trial SD of the returned rest position per axis, m
    rest_sd_m: 0.004
    # population mean elbow swivel at the rest point (P3: taken from the rest pose), deg
    swivel_rest_deg: {"P1": 20.0, "P2": 25.0, "P3": 0.0}
    # between-subject SD of the swivel at rest, deg
    swivel_subject_sd_deg: 8.0
    # population mean swivel change per metre of fingertip displacement along thorax x, y, z (forward, up, right), deg/m
    swivel_gradient_deg_per_m: [0.0, 40.0, -40.0]
    # population mean swivel change per metre of shoulder-fingertip distance (negative: the elbow rises sideways when the hand comes close), deg/m
    swivel_distance_deg_per_m: -60.0
    # between-subject SD of each gradient, deg/m
    swivel_gradient_sd_deg_per_m: 15.0
    # trial-to-trial SD of the swivel at the target, deg
    swivel_trial_sd_deg: 3.0
    # between-subject SD of the forearm pronation offset from palm-down, deg
    pronation_offset_sd_deg: 8.0
    # supination (-) and pronation (+) limits of the forearm, soft-saturated (AAOS normal ROM), deg
    pronation_limits_deg: [-80.0, 80.0]
    # P3 per-subject fraction of the palm-down pronation that is adopted (-)
    pronation_fraction_p3: [0.4, 0.8]
    # per-subject fraction of full arm length beyond which the trunk leans forward (-)
    comfortable_reach: [0.85, 0.93]
    # upper bound of the forward trunk lean, deg
    max_trunk_lean_deg: 35.0
    # per-recording white (frame-to-frame jitter) noise SD range, deg
    sensor_noise_deg: [0.05, 0.2]
    # random-walk drift of each angle, deg/sqrt(min)
    drift_deg_per_sqrt_min: 1.5
    # knot spacing of the smooth drift, s
    drift_knot_s: 1.0
    # the protocol's targets are virtual and touched by the avatar the suit drives: the subject steers the avatar, so the drift is compensated in proportion to the reach
    avatar_feedback: {"P1": false, "P2": false, "P3": true}
    # amputee: factor on swivel and endpoint trial variability (-)
    amputee_variability_factor: 2.0
    # side of the square table grid, m
    p1_grid_m: 0.4
    # rest point forward of the shoulder / arm length (-)
    p1_rest_forward_fraction: 0.4
    # grid centre lateral position / shoulder lateral offset (0 = body midline) (-)
    p1_grid_lateral_fraction: 0.5
    # per-subject table-top height below the shoulder, m
    p1_table_below_shoulder_m: [0.24, 0.32]
    # dataset 1 repetitions per target (count)
    p1_d1_repetitions: 15
    # dataset 2 movements towards random targets (count)
    p1_d2_movements: 35
    # automatic cue interval, uniform range, s
    p1_cue_period_s: [3.0, 4.0]
    # time the target number stays on the screen, s
    p1_cue_display_s: 2.0
    # diameter of the horizontal target circle, m
    p2_diameter_m: 0.5
    # circle centre forward of the shoulder / arm length (-)
    p2_centre_forward_fraction: 0.6
    # circle plane below the shoulder / arm length
    p2_centre_below_fraction: 0.35
    # circle centre lateral offset from the shoulder, m
    p2_centre_lateral_m: -0.05
    # green cue: reach out, touch and return, s
    p2_green_s: 2.0
    # red cue: wait at the centre, s
    p2_red_s: 5.0
    # repetitions per target and session (count)
    p2_repetitions: 4
    # repetitions per target (count)
    p3_repetitions: 5
    # near and far target distance from the shoulder / arm length (-)
    p3_distance_fraction: [0.6, 0.85]
    # left and right target azimuth from the shoulder (+ lateral), deg
    p3_azimuth_deg: [-35.0, 30.0]
    # low and high target elevation from the shoulder, deg
    p3_elevation_deg: [-35.0, 15.0]
    # rest pose elbow flexion, deg
    p3_rest_elbow_deg: 90.0
    # between-subject SD of the rest pose angles, deg
    p3_rest_jitter_deg: 5.0
    # pause at rest before the next target appears, s
    p3_pause_s: [1.0, 2.0]
    # contact time before the touched target disappears, s
    p3_touch_s: 0.1
    # per-subject lead of the gaze shift over hand onset, s
    gaze_lead_s: [0.1, 0.2]
    # per-subject fraction of the gaze shift done by the head (yaw and pitch) (-)
    head_gain: [0.5, 0.8]
    # between-subject SD of the head roll per degree of head yaw (-)
    head_roll_gain_sd: 0.1
    # per-subject duration of a head turn, s
    head_duration_s: [0.4, 0.6]
    # per-subject resting head pitch, deg
    head_neutral_pitch_deg: [-15.0, -5.0]
  # reading BVH, Axis Neuron and mapped CSV exports (source=folder)
  importer:
    # skeleton joint of the thorax (shoulder and head angles are relative to it); Perception Neuron: Spine3
    trunk_joint: "Spine3"
    # joint of the humerus
    upper_arm_joint: "RightArm"
    # joint of the forearm
    forearm_joint: "RightForeArm"
    # joint of the hand
    hand_joint: "RightHand"
    # joint of the head; null = no head angles
    head_joint: "Head"
    # joint whose end site is the fingertip (hand length); null = the hand's
    fingertip_joint: "RightHandMiddle3"
    # metres per BVH length unit (Axis Neuron: cm = 0.01)
    length_unit_m: 0.01
    # to the pipeline rate: poly = scipy resample_poly of the angles; linear = interpolation of the angles; slerp = of the joint rotations (docs/importing.md)
    resample: "poly"
    # without cue events: a reach end farther than this from every target gets no target, m; null = always the nearest
    max_target_distance_m: null
    # a BVH's upper_arm_joint must sit on the body's right (-X) of trunk_joint in the rest pose, else its Left/Right labels look swapped and the file is refused; false = a skeleton mirrored on purpose (docs/importing.md)
    check_arm_side: true
    # declares every recording another lab's joint-angle CSV: SPEC §2 column -> source column name, or {column, sign, offset_deg}; null = BVH, Axis Neuron or plain CSV by content (docs/importing.md)
    column_map: null
    # unit of a mapped CSV's angles (column_map only)
    angle_unit: "deg"
    # frame rate of a mapped CSV without a time column, Hz; null = time_column gives the times (column_map only)
    source_fs_hz: null
    # a mapped CSV's column of times in seconds; null = none, source_fs_hz gives the rate (column_map only)
    time_column: null
# SPEC §4 preprocessing
preprocess:
  # pipeline sampling rate, Hz (SPEC §2: 120)
  fs_hz: 120.0
  # longest NaN gap filled by interpolation; longer fails, s
  max_gap_s: 0.25
  # a recording shorter than this cannot be segmented, s
  min_duration_s: 3.0
  # low-pass filter
  filter:
    # low-pass cut-off, Hz (SPEC §4: 10)
    cutoff_hz: 10.0
    # Butterworth design order (SPEC §4: 6)
    order: 6
  # segmentation
  segment:
    # onset/offset threshold, fraction of the peak speed
    threshold_frac: 0.05
    # absolute floor of the onset threshold, deg/s (joint space)
    min_speed_deg_s: 10.0
    # pauses shorter than this (the hold at a target) are merged, s
    min_rest_s: 0.6
    # shorter bouts are noise, s
    min_duration_s: 0.25
    # rest kept before onset and after offset, s
    pad_s: 0.0
    # with cues: bouts peaking below this fraction of the window's peak speed are stray motion, not the movement
    min_bout_peak_frac: 0.25
  # samples per movement after time normalisation (t_max)
  n_samples: 200
  # session whose averages train models and give the normalisation scale
  train_session: {"P1": "d1", "P2": "s1", "P3": "s1"}
# SPEC §5
synergies:
  # keep the fewest components explaining more than this
  variance_threshold: 0.85
  # synergy variants: name -> DOFs stacked in X (SPEC §5)
  variants: {"syn5": ["sh_x", "sh_y", "sh_z", "el_x", "el_y"], "syn2": ["el_x", "el_y"]}
  # per variant, the DOF whose loading is made positive in component 1, 2, ... (PCA signs are arbitrary; cross-subject reconstruction needs one meaning); later components: their largest loading
  sign_reference: {"syn5": ["el_y", "sh_x"], "syn2": ["el_y", "el_x"]}
# SPEC §6
study1:
  # protocol of study 1 (SPEC §3: P1)
  protocol: "P1"
  # session the models are tested on
  test_session: "d2"
  # what the networks predict (SPEC §6)
  methodologies: {"synergy2": {"variant": "syn5", "components": 2}, "synergy1": {"variant": "syn2", "components": 1}, "direct": {"variant": null, "components": 0}}
  # LSTM depths M1, M2, M3
  layers: [1, 2, 3]
  # input sets by name: the source's scenario numbers, each its count of inputs (SPEC §6 table)
  inputs: ["2", "3", "4", "6"]
  # previous time steps per prediction (SPEC §6)
  window: 10
  # averages: the subject's averaged dataset-1 movements (our reading of the source; SPEC §6 does not say); movements: every single dataset-1 movement, activations by projection onto W
  train_on: "averages"
  # train_on averages: normalised = their preprocess.n_samples samples (about 105-155 Hz over a movement); fs = each resampled to its mean duration at preprocess.fs_hz, the test recordings' rate (docs/study1.md)
  average_time_base: "normalised"
  # network
  lstm:
    # LSTM units per layer (not in the source; docs/training.md)
    hidden_size: 32
    # dropout in each layer (SPEC §6: 10 %)
    dropout: 0.1
  # trainer
  training:
    # maximum epochs (early stopping ends sooner)
    epochs: 200
    # windows per step; 0 = full batch
    batch_size: 128
    # Adam learning rate
    learning_rate: 0.003
    # epochs without validation gain before stop
    patience: 10
    # no early stop before this epoch (rides out early bumps)
    min_epochs: 40
    # smallest validation-loss gain that counts
    min_delta: 1e-05
    # blocks held out for validation (0 = none: all epochs run)
    val_fraction: 0.2
    # samples per block of the blocked split
    val_block: 50
    # torch threads per job (one job per core)
    threads: 1
    # training arithmetic: bf16 = mixed precision (bf16 autocast of the forward pass, fp32 weights, loss and validation), fp32 = plain, auto = bf16 where the CPU has AMX (bf16 matrix tiles), else fp32 (docs/training.md)
    precision: "auto"
    # Adam as torch's fused CPU kernel, one call for all parameters (the same update up to float rounding, 3-5x faster a step); false = the per-tensor loop (docs/training.md)
    fused_adam: true
  # batched = a subject's models trained together as one batch, each with its own initial weights, validation split, data order, dropout stream, Adam state and early stopping (fp32 and batches of 1-1024 windows: otherwise one at a time); one_at_a_time = one model after another with torch's LSTM (docs/study1.md)
  grid_training: "batched"
  # cross-subject transfer (SPEC §6)
  cross_subject:
    # depth of the transferred models (SPEC §6: M2)
    layers: 2
    # input sets transferred, by name (SPEC §6: best 6, worst 2)
    inputs: ["6", "2"]
    # degrees of direct estimation from the model subject's elbow scaling (an amputee has none of their own) or the test subject's (protocol test only)
    direct_scaling: "model"
    # whose synergy matrix, mean and scaling reconstruct the elbow: test = the test subject's own (the source's protocol; an amputee has none), model = the model subject's, generic = pooled over the other subjects (both amputee-feasible)
    protocols: ["test", "model", "generic"]
  # subject of the trace figure (Fig 2.7); null = the first
  trace_subject: null
  # significance level of ANOVA/Tukey
  alpha: 0.05
# SPEC §7
study2:
  # protocol of study 2 (SPEC §3: P2)
  protocol: "P2"
  # session the models are tested on
  test_session: "s2"
  # the DRL arm and its data
  drl:
    # SAC runs (the DRL arm, its rollout and the DRL-Model and Hybrid models once per run): run k is subject DRL<k>, seeded by studies.study2.names.sac_seed(seed, 'DRL<k>'); study 2 reports both models' RMSEs over the runs and its tests per run and averaged
    sac_seeds: 3
    # SAC environment steps (SPEC §7: 200,000)
    total_steps: 200000
    # r = -b*error_p - c*|a|^2 - d*error_o
    reward:
      # weight of the fingertip-to-point error, 1/m
      b: 10.0
      # weight of the action energy ||a||^2 (-)
      c: 0.01
      # weight of the palm-down orientation error, 1/rad
      d: 0.5
    # SAC (stable-baselines3)
    sac:
      # Adam step size of all networks
      learning_rate: 0.001
      # replay buffer, transitions
      buffer_size: 200000
      # random-action warm-up, steps
      learning_starts: 2000
      # minibatch per gradient step
      batch_size: 512
      # Polyak averaging of the target critics
      tau: 0.01
      # discount (tracking is myopic)
      gamma: 0.95
      # environment steps (per env) between updates
      train_freq: 4
      # gradient steps per update
      gradient_steps: 1
      # hidden layers of actor and critics
      net_arch: [128, 128]
      # environments stepped together (DummyVecEnv)
      n_envs: 1
      # torch intra-op threads during training
      torch_threads: 1
      # checkpoint interval, env steps
      checkpoint_every: 50000
      # progress line interval, env steps
      progress_every: 10000
      # true: SB3's SAC update with fewer operator calls (drl.lean_sac.LeanSAC: the same arithmetic, order and draws, bit-identical weights, tested); false: SB3's own SAC.train
      lean_update: true
      # true (needs lean_update): the lean update on flat parameter buffers with the critics' layers batched (drl.fused_sac.FusedSAC: the same arithmetic, order and draws, bit-identical weights where the BLAS gives a batched product the same sums as one at a time, tested); false: the lean update as it is
      fused_update: true
    # rollout repetitions per target (SPEC §7: 4)
    repetitions: 4
    # the rollout fails if any target's mean fingertip error exceeds this, m
    max_mean_error_m: 0.03
  # the network inputs' columns: study 2's one input set (SPEC §7)
  input_columns: ["sh_x", "sh_y", "sh_z"]
  # previous time steps per prediction
  window: 10
  # CNN-LSTM (SPEC §7)
  network:
    # filters of the 1-D convolution
    conv_channels: 32
    # kernel of the 1-D convolution, frames
    kernel_size: 3
    # units per LSTM layer (SPEC §7: 256)
    lstm_hidden: 256
    # LSTM layers (SPEC §7: 2)
    lstm_layers: 2
    # dropout between and after the LSTMs
    dropout: 0.1
  # trainer (docs/study2.md)
  training:
    # maximum epochs (early stopping ends sooner)
    epochs: 150
    # windows per step; 0 = full batch
    batch_size: 256
    # Adam learning rate
    learning_rate: 0.001
    # epochs without validation gain before stop
    patience: 15
    # no early stop before this epoch (rides out early bumps)
    min_epochs: 20
    # smallest validation-loss gain that counts
    min_delta: 1e-05
    # blocks held out for validation (0 = none: all epochs run)
    val_fraction: 0.2
    # samples per block of the blocked split
    val_block: 50
    # torch threads per job (one job per core)
    threads: 1
    # training arithmetic: bf16 = mixed precision (bf16 autocast of the forward pass, fp32 weights, loss and validation), fp32 = plain, auto = bf16 where the CPU has AMX (bf16 matrix tiles), else fp32 (docs/training.md)
    precision: "auto"
    # Adam as torch's fused CPU kernel, one call for all parameters (the same update up to float rounding, 3-5x faster a step); false = the per-tensor loop (docs/training.md)
    fused_adam: true
  # Human-Avg training data: mean = the across-subject average movement per target of the other subjects; subjects = each other subject's own averages
  human_avg: "mean"
  # scarce data, augmentation (SPEC §7)
  scenario_b:
    # targets of the Human-Sparse data (SPEC §7)
    human_targets: [1, 3, 5, 7]
    # targets the Hybrid model adds from DRL-Data
    drl_targets: [2, 4, 6, 8]
    # the one repetition (1-based, per target) taken from each source
    repetition: 1
  # subject of the trace figure (Fig 3.7); null = the first
  trace_subject: null
  # significance level of ANOVA/Tukey
  alpha: 0.05
# SPEC §8
study3:
  # protocol of study 3 (SPEC §3: P3)
  protocol: "P3"
  # session the models are tested on; null = the last test_repetitions repetitions per target of the training session (the cohort's P3 has one session)
  test_session: null
  # repetitions per target held out for testing (test_session null)
  test_repetitions: 1
  # DOFs of the study-3 synergies (SPEC §5 5-DOF variant; must hold el_x, el_y); fitted on the training repetitions only (docs/study3.md)
  synergy_dofs: ["sh_x", "sh_y", "sh_z", "el_x", "el_y"]
  # synergies whose activations are predicted; null = the fewest explaining more than synergies.variance_threshold
  components: null
  # input sets: name -> columns (SPEC §8: 3DOF shoulder, 6DOF + head)
  inputs: {"3dof": ["sh_x", "sh_y", "sh_z"], "6dof": ["sh_x", "sh_y", "sh_z", "hd_x", "hd_y", "hd_z"]}
  # previous time steps per prediction, frames
  window: 10
  # synergy-space CNN-LSTM (SPEC §8)
  network:
    # filters of the 1-D convolution
    conv_channels: 32
    # kernel of the 1-D convolution, frames
    kernel_size: 3
    # units per LSTM layer (SPEC §7: 256)
    lstm_hidden: 256
    # LSTM layers (SPEC §7: 2)
    lstm_layers: 2
    # dropout between and after the LSTMs
    dropout: 0.1
  # trainer (docs/study3.md: sized for minutes on 2 cores)
  training:
    # maximum epochs (early stopping ends sooner)
    epochs: 40
    # windows per step; 0 = full batch
    batch_size: 128
    # Adam learning rate
    learning_rate: 0.001
    # epochs without validation gain before stop
    patience: 6
    # no early stop before this epoch (rides out early bumps)
    min_epochs: 12
    # smallest validation-loss gain that counts
    min_delta: 1e-05
    # blocks held out for validation (0 = none: all epochs run)
    val_fraction: 0.2
    # samples per block of the blocked split
    val_block: 50
    # torch threads per job (one job per core)
    threads: 1
    # training arithmetic: bf16 = mixed precision (bf16 autocast of the forward pass, fp32 weights, loss and validation), fp32 = plain, auto = bf16 where the CPU has AMX (bf16 matrix tiles), else fp32 (docs/training.md)
    precision: "auto"
    # Adam as torch's fused CPU kernel, one call for all parameters (the same update up to float rounding, 3-5x faster a step); false = the per-tensor loop (docs/training.md)
    fused_adam: true
  # keep every n-th training window per movement (120 Hz windows share 9 of 10 frames with their neighbour); 1 = all
  train_stride: 3
  # G-Model: training repetitions per target and subject (the first)
  generic_repetitions: 1
  # G-Model-AVG data: fs = each across-subject average resampled to its mean duration at preprocess.fs_hz (the stream's time base); normalised = the preprocess.n_samples samples of the averages
  average_time_base: "fs"
  # forward-kinematics arm: sidecar = the recording's JSON segments (fixed_arm when absent); fixed = fixed_arm for everyone
  arm: "sidecar"
  # fixed arm (cohort mean stature 1.72 m)
  fixed_arm:
    # upper arm length, m (0.186 x 1.72 m)
    upper_arm_m: 0.32
    # forearm length, m (0.146 x 1.72 m)
    forearm_m: 0.251
    # hand length to the fingertip, m
    hand_m: 0.186
  # a target counts as touched within this fingertip distance, m
  touch_radius_m: 0.05
  # train the goal G-Models goal_<input set> (the target's position relative to the shoulder as an input too; needs targets in every sidecar)
  goal_models: true
  # the goal as a vision system gives it: the goal models are also evaluated (offline, and in the closed loop as <export>@<name>) with these errors (docs/study3.md, docs/closed_loop.md)
  goal_errors: {"noise2cm": {"sd_cm": 2.0, "wrong_share": 0.0}, "noise5cm": {"sd_cm": 5.0, "wrong_share": 0.0}, "wrong10": {"sd_cm": 0.0, "wrong_share": 0.1}}
  # generic models exported to TorchScript (<g|gavg|goal>_<input set>)
  export: ["g_3dof", "g_6dof", "gavg_3dof", "gavg_6dof", "goal_3dof", "goal_6dof"]
  # subject of the trace and fingertip figures; null = the first
  trace_subject: null
  # the closed-loop virtual amputee (docs/closed_loop.md)
  closed_loop:
    # blocks: episodes per condition, subject and target (every target once a block, the user learning on)
    repetitions: 5
    # visual feedback delay, s (literature: 0.10-0.15)
    feedback_delay_s: 0.12
    # interval of visually guided re-planning, s
    replan_s: 0.1
    # feedback gain onto the planned fingertip path, 1/s
    gain_per_s: 4.0
    # damped-least-squares damping of the shoulder Jacobian, m
    damping_m: 0.05
    # shoulder angular speed limit per joint, deg/s
    max_speed_deg_s: 180.0
    # shortest re-planned (corrective) movement, s
    min_correction_s: 0.3
    # signal-dependent motor noise, SD as a fraction of a step
    motor_noise: 0.05
    # white noise on the streamed angles (IMU jitter), deg
    sensor_noise_deg: 0.1
    # a seated trunk (flexion, lateral bending, axial rotation about the hip) moves the shoulder's base; false: the shoulder's base is fixed
    trunk: true
    # trunk ranges, deg: flexion (forward +), lateral bending (to the right +), axial rotation (right shoulder forward +); within seated thoracolumbar ranges (docs/closed_loop.md)
    trunk_range_deg: {"tr_flex": [-10.0, 40.0], "tr_bend": [-25.0, 25.0], "tr_rot": [-35.0, 35.0]}
    # trunk angular speed limit per DOF, deg/s
    trunk_max_speed_deg_s: 60.0
    # multiplier of the trunk's effort weight (1: the kinetic-energy metric of the segments, docs/closed_loop.md)
    trunk_effort: 1.0
    # rate at which the trunk returns upright where the task leaves it free (null space of the fingertip), 1/s
    posture_per_s: 1.0
    # the compensation condition's elbow: the share per second of the trunk's fingertip displacement it takes over, 1/s (docs/closed_loop.md)
    compensation_gain_per_s: 4.0
    # step of the user's internal model of a prosthetic elbow (normalised LMS, per frame; 0: no learning, the elbow believed fixed), docs/closed_loop.md
    learning_rate: 0.003
    # first-order lag of the prosthetic elbow's motor, s (0: none)
    actuator_tau_s: 0.1
    # a reach not touched by then failed, s
    time_limit_s: 4.0
    # time at the target after the touch, s
    hold_s: 0.25
    # longest return to rest, s
    return_limit_s: 3.0
    # end-of-reach window checked for oscillation, s
    settle_window_s: 1.0
    # an elbow swing larger than this counts as a reversal, deg
    swing_deg: 0.5
    # rest frames streamed before the target appears, s
    warmup_s: 0.5
    # P3 subjects simulated as users; null = every P3 subject
    subjects: null
    # subject of the animation and path figure; null = the first
    animation_subject: null
    # frames per second of the animation (GIF)
    animation_fps: 12
  # the live path (docs/realtime.md): training filter of the exports, frame rules of the service, the ensemble
  live:
    # the service low-passes every input causally (preprocess.filter's design; off: raw frames, also for the live-path cases and the causal training data)
    filter: true
    # inputs the exported generic models are trained on: zero_phase = the offline study's sosfiltfilt; causal = low-passed as the live path does (docs/study3.md: chosen by measurement)
    train_filter: "causal"
    # an input angle beyond ±this is a bad frame (out_of_range), deg; finite
    input_bound_deg: 360.0
    # a goal coordinate (a goal model's target relative to the shoulder) beyond ±this is a bad frame (out_of_range), cm; finite
    goal_bound_cm: 200.0
    # range of motion the answers are clamped to, deg (AAOS: pronation/supination 80, flexion 0-150)
    rom_deg: {"el_x": [-80.0, 80.0], "el_y": [0.0, 150.0]}
    # a seq more than this ahead is a stray (seq_jump), frames (1 s)
    max_jump: 120
    # consecutive frames of a new numbering that restart the stream
    resync_frames: 3
    # ensemble spread (SD, either DOF) above which an answer is sent as unsure, deg; null = never
    unsure_sd_deg: null
    # the ensemble export (a confidence)
    ensemble:
      # export whose ensemble is trained (<g|gavg>_<input set>)
      model: "g_6dof"
      # models trained with different seeds in the ensemble export <model>_ensemble.ts; 1 = no ensemble (docs/study3.md: 1, chosen by measurement)
      members: 1
# the study on real people (UE_ADLdatabase)
real:
  # run the study on real people (docs/real_people.md)
  enabled: true
  # the shipped UE_ADLdatabase files (relative to the workflow folder)
  folder: "resources/ue_adl"
  # UE_ADL subjects in the study; null = all 16 (ADL001-ADL016)
  subjects: null
  # SPEC name -> database column, sign, offset (io.mapped); the sh_* are the database's three shoulder angles in its own convention
  column_map: {"sh_x": {"column": "Shoulder internal-external rotation", "sign": 1, "offset_deg": 0.0}, "sh_y": {"column": "Shoulder flexion-extension", "sign": 1, "offset_deg": 0.0}, "sh_z": {"column": "Shoulder horiz abd-adduction", "sign": 1, "offset_deg": 0.0}, "el_x": {"column": "forearm pronation-supination", "sign": -1, "offset_deg": 0.0}, "el_y": {"column": "elbow flexion-extension", "sign": 1, "offset_deg": 0.0}}
  # per-subject sign overrides of column_map (ADL009 faced the other way: docs/real_people.md)
  subject_signs: {"ADL009": {"el_x": 1, "sh_y": -1}}
  # scapula input columns -> database columns (deg, the database's convention, not SPEC §2 angles)
  scapula: {"scap_x": "Scap_X", "scap_y": "Scap_Y", "scap_z": "Scap_Z"}
  # unit of the database angles
  angle_unit: "deg"
  # rate of the database's angles, Hz
  source_fs_hz: 100.0
  # task sets studied apart (F forward, A across, D drink, C comb)
  task_sets: {"reaches": ["F", "A"], "all": ["F", "A", "D", "C"]}
  # input sets by name: the shoulder angles, and with the scapula's
  input_sets: {"shoulder": ["sh_x", "sh_y", "sh_z"], "scapula": ["sh_x", "sh_y", "sh_z", "scap_x", "scap_y", "scap_z"]}
  # the synthetic cohort run through the same code beside them (its input sets: those without scapula columns); null = none
  cohort_protocol: "P1"
  # trials trained on
  train_trials: [1, 2, 3]
  # trials tested on
  test_trials: [4, 5]
  # study-1 methodologies compared (names of study1.methodologies)
  methodologies: ["synergy2", "synergy1", "direct"]
  # LSTM depth of every model (SPEC §6 transfer: M2)
  layers: 2
  # every n-th training window of the personal models (neighbours share 9 of 10 frames; the stage's CPU budget, docs/real_people.md)
  train_stride: 8
  # trainer of the personal models (study 1's)
  training:
    # maximum epochs (early stopping ends sooner)
    epochs: 200
    # windows per step; 0 = full batch
    batch_size: 128
    # Adam learning rate
    learning_rate: 0.003
    # epochs without validation gain before stop
    patience: 10
    # no early stop before this epoch (rides out early bumps)
    min_epochs: 40
    # smallest validation-loss gain that counts
    min_delta: 1e-05
    # blocks held out for validation (0 = none: all epochs run)
    val_fraction: 0.2
    # samples per block of the blocked split
    val_block: 50
    # torch threads per job (one job per core)
    threads: 1
    # training arithmetic: bf16 = mixed precision (bf16 autocast of the forward pass, fp32 weights, loss and validation), fp32 = plain, auto = bf16 where the CPU has AMX (bf16 matrix tiles), else fp32 (docs/training.md)
    precision: "auto"
    # Adam as torch's fused CPU kernel, one call for all parameters (the same update up to float rounding, 3-5x faster a step); false = the per-tensor loop (docs/training.md)
    fused_adam: true
  # leave-one-subject-out generic models
  generic:
    # leave-one-subject-out generic models trained, by study-1 methodology (synergy2 in the generalised synergy space = study 3's G-Model)
    methodologies: ["synergy2", "direct"]
    # first training trials per task of each other subject (SPEC §8: 1)
    repetitions: 1
    # every n-th training window: 15 people's first trials at about a personal model's cost (docs/real_people.md)
    train_stride: 40
    # trainer of the generic models (study 3's epoch budget)
    training:
      # maximum epochs (early stopping ends sooner)
      epochs: 40
      # windows per step; 0 = full batch
      batch_size: 128
      # Adam learning rate
      learning_rate: 0.003
      # epochs without validation gain before stop
      patience: 6
      # no early stop before this epoch (rides out early bumps)
      min_epochs: 12
      # smallest validation-loss gain that counts
      min_delta: 1e-05
      # blocks held out for validation (0 = none: all epochs run)
      val_fraction: 0.2
      # samples per block of the blocked split
      val_block: 50
      # torch threads per job (one job per core)
      threads: 1
      # training arithmetic: bf16 = mixed precision (bf16 autocast of the forward pass, fp32 weights, loss and validation), fp32 = plain, auto = bf16 where the CPU has AMX (bf16 matrix tiles), else fp32 (docs/training.md)
      precision: "auto"
      # Adam as torch's fused CPU kernel, one call for all parameters (the same update up to float rounding, 3-5x faster a step); false = the per-tensor loop (docs/training.md)
      fused_adam: true
  # cross-subject reconstructions, as study1.cross_subject.protocols
  calibrations: ["test", "model", "generic"]
# tracking
mlflow:
  # MLflow tracking URI; null = sqlite store results/mlflow/mlflow.db (absolute path), or an http:// tracking server
  tracking_uri: null
  # experiments are <prefix>-<stage>
  experiment_prefix: "synergy-elbow"
  # log runs to MLflow (results on disk regardless)
  enabled: true
# how jobs run (not what they compute)
execution:
  # a local run's jobs start in forks of one process that has imported their libraries (synergy_elbow.plumbing.jobserver; a job's imports cost more CPU than most jobs' work); false = a fresh interpreter a job. Cluster jobs never use it
  job_server: true
