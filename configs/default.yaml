# PhotoAgent default configuration. Every key can be overridden with `-o section.key=value`
# on any command, with `--config FILE` (a YAML file of the same shape), or in run.yaml.
# Units follow DESIGN.md §3: metres and radians in code, degrees only in keys ending in _deg.

run:
  # The embedded default: the simulated world and the offline planner.
  scene: teddy_lab
  instruction: "Give the teddy bear a close-up shot."
  seed: 0

camera:
  # The wrist camera: a RealSense D435i colour stream (69 x 42 deg at 16:9), used at 4:3.
  width: 640
  height: 480
  vertical_fov_deg: 42.0

robot:
  # The simulated arm: a Franka Panda on a planar mobile base (x, y, yaw).
  base_height: 0.55          # top of the mobile base, where the arm is mounted (m)
  base_size: [0.45, 0.4]
  camera_mount:              # T_flange_cam: the camera on the hand, looking along its z
    xyz: [0.0, 0.0, 0.12]
    rpy_deg: [0.0, 0.0, 0.0]
  home_joints: [0.0, -0.6, 0.0, -2.2, 0.0, 1.9, 0.785]
  allow_base_motion: true    # whole-body IK moves the base only when the arm cannot reach
  base_search_radii: [0.45, 0.65]
  ik_tolerance_m: 0.001
  ik_tolerance_deg: 0.5
  ik_restarts: 20
  ik_iterations: 60
  clearance_m: 0.01          # minimum distance to the scene and the base
  planning_scene:            # the obstacles it knows: voxels of the world model's points
    voxel_m: 0.03
    min_points: 2            # fewer points in a voxel: noise, not an obstacle
    floor_margin_m: 0.015    # points this near the floor are the floor (its own model) ...
    floor_noise_sigmas: 3.0  # ... or nearer than this many times the depth noise there,
    floor_tile_m: 0.25       # measured per tile from the points below the floor
    occluded_depth_m: 0.25   # behind each surface the depth camera or the lidar measured,
                             # this much is hidden; from every view, crossed by no ray: solid
    lidar_column_m: 2.0      # above a lidar hit, solid to this height where no ray went
    continuation_m: 0.2      # a seen surface goes on this far sideways into unseen space
    unseen_range_m: 2.0      # ... all this within 2 m (sideways) of the capture's cameras
    carve_margin_m: 0.03     # a ray is free up to this short of its surface (depth noise)
    ray_stride_px: 4         # every 4th pixel's ray, each way
    base_inflation_m: 0.05   # the base keeps this off blocked floor (its odometry drifts)
    footprint_height_m: 0.6  # the base keeps off floor under anything seen below this (its
                             # top is 0.55 m; the arm's first link, to 0.69 m, is checked
                             # against the voxels; the lidar sees table legs)
  motion:                    # joint-space planning (robots/trajectory.py: OMPL RRT-Connect)
    timeout_s: 5.0
    resolution: 0.005        # collision checks along each edge, share of the space's extent
    dt_s: 0.01               # trajectory samples (each one checked, and followed)
    speed_scale: 0.5         # of the limits below
    joint_velocity: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]   # Panda datasheet (rad/s)
    joint_acceleration: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]   # (rad/s^2)
    base_velocity: [0.5, 0.5, 1.0]         # x, y (m/s), yaw (rad/s)
    base_acceleration: [0.5, 0.5, 1.0]
    base_margin_m: 0.5       # the base may leave the box of its start and goal by this
    scan_every_m: 0.1        # the base lidar scans while driving: a blocked path stops it
  localisation:              # each lidar scan while driving is matched to the capture's
    enabled: true            # (robots/localisation.py); off: odometry alone, drift grows
    match_m: 0.1             # a hit pairs with the nearest map hit this near
    line_m: 0.05             # map hits this near each other make the line a hit lies on
    noise_m: 0.01            # the lidar's range noise (Huber weights beyond it)
    prior_m: 0.05            # the odometry's pose as a prior: this sure ...
    prior_deg: 3.0
    iterations: 20
    min_matches: 30          # fewer paired hits: no fix, the odometry stands
    max_correction_m: 0.15   # a fix further than this from the odometry is not believed
    max_correction_deg: 5.0
  pose_errors:               # the sim robot's belief of its own pose vs the truth (sim/pose_errors.py)
    enabled: true
    hand_eye_m: [0.001, 0.002]     # camera off the calibrated mount: a length drawn in this range
    hand_eye_deg: [0.2, 0.5]       # ... and a turn; fixed per run
    encoder_sigma_deg: 0.01        # joint encoder noise at each reached configuration
    odometry_m_per_m: 0.015        # base drift per metre driven (standard deviations)
    odometry_deg_per_m: 1.0

capture:
  # The sim camera's errors (photoagent/sim/sensor.py): d435, a D435-class active-stereo
  # RGB-D camera; ideal, the exact renders (an ablation).
  sensor: d435
  d435:
    baseline_m: 0.05           # between the two imagers
    disparity_noise_px: 0.08   # sigma_z = z^2 * this / (f * baseline)
    min_depth_m: 0.28          # nearer: no depth
    max_depth_m: 10.0
    dark_below: 0.06           # grey level (0-1) under which the pattern is lost ...
    dark_hole_share: 0.5       # ... on this share of the pixels
    saturated_at: 250          # specular highlights (every channel this bright): no depth
    jump_fraction: 0.05        # a depth jump of this share in a 3x3 window ...
    flying_share: 0.5          # ... gives this share of its pixels a depth in between
    exposure_sigma: 0.08       # per-frame log gain
    white_balance_sigma: 0.02  # per-frame, per-channel log gain
    colour_noise: 2.0          # per-pixel standard deviation (levels of 255)
    intrinsics_error: 0.005    # calibration vs lens: share of f, and of the size for cx, cy
  # Every source's depth goes through the camera pipeline's edge filter before it is
  # written (photoagent/depth_filter.py): mixed pixels at depth jumps out.
  depth_filter:
    enabled: true
    window_px: 5
    max_incidence_deg: 80.0    # a surface seen more obliquely than this counts as a jump
    noise_sigmas: 6.0          # ... beyond this much of the depth noise
    near_tolerance_m: 0.005    # at a jump, pixels this near the nearest depth stay (edges)
    baseline_m: 0.05           # the depth camera's datasheet (a D435): stereo baseline
    disparity_noise_px: 0.08   # and subpixel disparity noise: sigma_z = z^2 * this / (f * b)
  views: 6                   # the paper uses 5-7 initial views
  arc_deg: 70.0              # azimuth span of the initialisation arc around the focus
  elevation_spread_deg: 10.0 # the arc rises and falls by this much, for parallax in height
  # Alternatives tried, nearest first, when a view is unreachable or collides.
  replace_azimuth_deg: [8.0, 16.0]
  replace_elevation_deg: [8.0, 16.0]
  replace_radius_fraction: [0.15, 0.3]
  # Folder sources.
  max_image_side: 960        # larger images are shrunk (intrinsics follow)
  min_views: 3               # fewer readable images is an error
  allow_damaged: false       # a damaged image (a truncated JPEG) is an error; true: taken as decoded
  # Live cameras (realsense, opencv:N).
  interval_s: 1.0            # between frames, while the camera is moved
  realsense_warmup_frames: 30
reconstruct:
  import_ply: null           # a 3DGS PLY (INRIA, gsplat, nerfstudio, AnySplat) to use instead of training
  max_side: 320              # training and held-out resolution: the longer image side
  # auto: auto_iterations.passes over every training view, times sqrt(a view's pixels /
  # reference_pixels), clamped to [min, max]; or an integer
  iterations: auto
  auto_iterations: {passes: 30, reference_pixels: 76800, min: 400, max: 3000}
  # Stop before the planned count once the training loss has levelled off: after the
  # densification, when the mean loss of the last `window` iterations is less than
  # `min_improvement` (a share) below that of the window before. Judged on the training
  # views only: the held-out view stays out of every decision, so its PSNR stays a test.
  early_stop: {enabled: true, window: 100, min_improvement: 0.01}
  # Per-view exposure and white balance: each training view but the one nearest the
  # held-out view learns an affine colour transform (3x3 + offset, from identity) applied
  # to its render before the loss; renders of the world model use none. auto: for photo
  # sets without poses (several cameras, times of day), and for posed RGB-D views whose
  # colours of one surface differ by a log gain over 0.02 (auto-exposure, white balance)
  appearance:
    enabled: auto
    lr: 0.02
    regularisation: 0.1      # weight of the mean square departure from identity
  # Capture poses refined with the Gaussians: each training view but the colour anchor
  # learns a small SE(3) correction of its believed pose (world/pose_refinement.py); the
  # anchor keeps the frame the robot plans in. Off: the sim views' believed poses agree
  # under a training pixel, and refinement cost 0.7-1.4 dB held out on teddy_lab and
  # cup_can (bench_world_fidelity.py, seed 0, 66b9c9f; docs/pages/world-model.md). For
  # captures whose base drives between views (odometry drift, 1.5% of the distance)
  pose_refinement:
    enabled: false
    # Adam's step, held (a decaying step stopped short: a view is visited some 70 times)
    lr: 5.0e-3
    regularisation: 0.01     # weight of the squared correction (rad, and shares of the scene's extent)
  # Sky and far background of captures without depth, which SfM leaves empty: Gaussians on a sphere
  # radius_factor times as far as the farthest camera or scene point, `pixels` training
  # pixels apart, coloured from the views along their rays.
  sky:
    enabled: true
    radius_factor: 10.0
    pixels: 8.0
    scale_fraction: 0.6      # a Gaussian's scale, as a share of the spacing
    opacity: 0.9
  seed: 0
  sh_degree: 1
  # Kept out of training: `reference` (the capture's reference view, in the middle of the
  # sim arc, so its neighbours surround it and PSNR measures interpolation), or an index.
  heldout_view: reference
  background: mean           # where there are no Gaussians: mean, or an RGB triple in [0, 1]
  init:                      # RGB-D fusion
    cell_pixels: 2.0         # fusion cell side, in training pixels at the point's depth
    scale_fraction: 0.35     # initial Gaussian scale, as a share of its cell's side
    edge_ratio: null         # e.g. 0.05 on a depth sensor: leave out pixels where depth jumps
                             # by more than this share (flying pixels); null keeps them all
    budget_fraction: 0.85    # the initial Gaussians fit in this share of max_gaussians
    depth_trunc: 8.0         # ignore depth beyond this (m)
    opacity: 0.9
  max_gaussians: 60000
  lambda_dssim: 0.2
  lambda_depth: 0.1
  # 3DGS's rates, twice as fast for scales, opacity and colour: 400 iterations, not 30k
  lr: {means: 1.6e-4, means_final: 1.6e-6, quats: 1.0e-3, scales: 1.0e-2, opacity: 0.1, sh: 5.0e-3}
  # from, until: iterations, or shares of the iterations (so a longer run, of many sparse
  # SfM points, keeps densifying through its middle half)
  densify: {from: 0.25, until: 0.75, every: 100, grad_threshold: 0.0002, percent_dense: 0.01,
            prune_opacity: 0.005, prune_scale: 0.2}
detect:
  # sim: the simulator's instance masks and labels (an oracle: detections.json records
  # oracle: true); learned: the geometric clusters named by a model trained on renders of
  # the embedded world; owlvit, owlv2, grounding_dino: an open-vocabulary detector
  # (transformers) asked for the instruction's nouns; geometric: clusters only, the subject
  # named after the instruction's noun.
  backend: auto              # learned for sim runs (sim only when named), else the first of
                             # owlvit, owlv2, grounding_dino whose model is set, else geometric
  learned:
    model: null              # a folder with segmenter.pt, classifier.pt, model.json;
                             # null: data/models/perception
  # model: a local checkpoint directory, or a Hugging Face model id that transformers
  # downloads on first use (google/owlvit-base-patch32, google/owlv2-base-patch16-ensemble,
  # IDEA-Research/grounding-dino-tiny)
  owlvit:
    model: null
    threshold: 0.1
    queries: []              # labels to look for besides the instruction's nouns
  owlv2:
    model: null
    threshold: 0.1
    queries: []
  grounding_dino:
    model: null
    threshold: 0.35          # a box is kept when its best query token scores above this,
    text_threshold: 0.25     # and named when it scores above this (the original demo's values)
    queries: []
  faces: true                # MediaPipe FaceMesh (Haar cascades without it): head yaw, facing
  min_pixels: 30             # fewer mask pixels in a view: the object is not seen there
  discovery:                 # support planes (RANSAC) and clusters (DBSCAN)
    focus_radius_fraction: 0.6   # points within this share of the camera distance of the focus
    voxel: 0.01
    plane_distance: 0.012
    max_planes: 4
    min_plane_share: 0.15    # a plane with fewer of the points is an object face, not a support
    min_plane_total_share: 0.05  # ... and of all the points near the focus (not only those left)
    horizontal_tolerance_deg: 15.0
    cluster_eps: 0.025
    cluster_min_points: 8
    min_cluster_points: 40
  confident_score: 0.5       # a label scored below this is reported unsure (label_candidates)
  # Look again (photoagent/world/search.py) for a thing the instruction names that was not
  # found, found unsure (below confident_score), or with less than min_seen_share of its
  # box's top and sides seen by the capture.
  search:
    views: 4                 # at most this many views taken to search, in all (`photoagent
                             # run` takes them: capture --more)
    min_seen_share: 0.33
    grid: 12                 # target points: this many across the focus radius
    width: 96                # the planned views are rendered this wide (pixels)
parse-intent:
  backend: offline           # offline (the photographer's vocabulary), openai (config lmm), replay
  instruction: null          # overrides run.yaml's instruction for this stage (--instruction)
  reference: null            # a reference photo to compose like (--reference IMAGE)
  # offline: also read words the lexicon lacks by sentence embedding (all-MiniLM-L6-v2,
  # reasoning/paraphrase.py). Off: on the evaluation sets it did not raise the accuracy.
  paraphrase: false
  replay_from: null          # LMM records to replay; default: this run's parse-intent/lmm
  prompt: parse_intent.v1    # photoagent/reasoning/prompts/<prompt>.md and .user.md

lmm:
  # Any OpenAI-compatible chat-completions server: OpenAI (GPT-4.1, as in the paper) or a
  # local vLLM / Ollama / llama.cpp server (set base_url, e.g. http://localhost:8000/v1).
  base_url: null             # null: $OPENAI_BASE_URL, else api.openai.com
  model: gpt-4.1
  api_key_env: OPENAI_API_KEY  # the environment variable holding the key
  timeout_s: 60.0
  max_attempts: 3            # a malformed answer, a timeout or a 5xx is retried this often
  backoff_s: 1.0             # wait before the second attempt, doubled after each
  temperature: 0.0

solve:
  arm: auto                  # auto: the simulated arm for sim captures, else none (no check)
  # The worded view x* is taken when the robot can take it, checked as execute checks it
  # (execute.safety: the workspace box, the camera's clearance, IK and collisions, the
  # path from where the arm stands: photoagent/robots/feasibility.py). Else the best
  # photo within reach: views on x*'s line of sight inside the workspace, then these
  # single-axis departures, then views part of the way to the nearest capture views
  # (where the arm has stood), each scored by reflect's critic in the world model;
  # solve.json's `tradeoff` says what was given up.
  alternatives_rho_fraction: [0.1, 0.2, 0.35, 0.5]
  alternatives_phi_deg: [5.0, 10.0, 20.0, 30.0]
  alternatives_theta_deg: [15.0, 30.0, 45.0]
  alternatives_toward_captures: 6   # a quarter, half, three quarters and all the way
  servo:
    max_shift_fraction: 0.05   # one update moves the anchor by at most 5% of the image width
    tolerance_px: 0.5
    max_updates: 20
  # Where the world model can be trusted (photoagent/world/coverage.py): a view's coverage
  # is the share of its frame whose rendered surface at least min_views capture views saw
  # (inside their frustum, at the depth they hold there). Coverage never moves the worded
  # view: below min_share, solve.json lists next-best views toward what T* did not see,
  # and reflect chooses no candidate below it while a covered one scored.
  coverage:
    enabled: true
    min_share: 0.9
    width: 96                # pixels across a scored view (the camera's aspect)
    min_views: 2
    depth_tolerance: 0.05    # a view saw a point within this share of the depth it holds
    min_alpha: 0.5           # rendered opacity from which a pixel has a surface
    next_best_views: 4       # at most this many views proposed
  # Look before trading: when the worded view was refused for touching unseen space or
  # for its path, `photoagent run` takes the next-best views toward it once (capture
  # --more, each a step), rebuilds the world model and solves again.
  look_first: true

reflect:
  critic: offline      # offline (photoagent/reasoning/critic.py), lmm (config lmm), replay
  prompt: critic.v1    # photoagent/reasoning/prompts/<prompt>.md and .user.md (lmm critic)
  replay_from: null    # LMM records to replay; default: this run's reflect/lmm
  K: 3                 # iterations of Algorithm 1
  epsilon: 0.2         # stop when the best score gains less than this
  delta_theta_deg: 8.0
  delta_phi_deg: 8.0
  delta_rho_fraction: 0.1
  # Never worse than solve: a candidate replaces solve's T* only when it scores this much
  # above it (critic points, 1-5), stays in covered space and keeps every requirement
  # solve's view meets (the subject whole, where asked, the required objects in frame).
  margin: 0.25

execute:
  driver: auto         # auto: the simulated arm for sim captures; else sim, ur, xarm, rosbridge
  confirmed: false     # a real arm moves only when confirmed (--yes); else a dry run validates
  camera: null         # the photo on a real arm: realsense or opencv:N (null: no photo)
  safety:              # checked at every waypoint before anything moves (robots/safety.py)
    workspace_min: [-2.0, -2.0, 0.05]   # the camera centre stays in this world box (m)
    workspace_max: [2.0, 2.0, 2.0]
    clearance_m: 0.03    # camera body to the world model's points (reconstruct/points.ply)
    max_step_m: 0.25     # a motion is split into waypoints this far apart at most
    max_step_deg: 30.0
    lifts_m: [0.2, 0.4]  # when the straight path fails: lift, cross at that height, come down
    known_within_m: 2.0  # a camera with no world-model point this near is in unknown space:
    #                      refused (null: not checked, at the user's risk)
  registration:        # before the photo, the wrist camera's depth is registered to the
    enabled: true      # world model (world/registration.py): a camera further than the
    voxel_m: 0.005     # tolerance from T* moves by the difference, checked like any motion
    max_pair_m: 0.03   # ICP pairs a view point with a model point this near
    max_depth_m: 1.2   # view pixels nearer than this (the depth noise grows with z^2)
    iterations: 30
    min_points: 500    # fewer depth pixels: nothing to register
    min_fitness: 0.5   # less overlap with the model: not believed
    max_shift_m: 0.05  # a registration further than this from the belief: not believed
    probe_m: 0.01      # repeatable: from this far off (and as many degrees as cm turned)
    repeat_m: 0.002    # ... it ends this near the first registration, else not believed
    repeat_deg: 0.2    # (a plane, or a shape the camera can slide along)
    max_turn_deg: 3.0
    tolerance_m: 0.003 # nearer than this to T*, and turned less: no correction
    tolerance_deg: 0.3
    attempts: 2        # corrections at most

arm:
  # The real arms' drivers (execute.driver, solve.arm); hand-eye is robot.camera_mount.
  base_in_world:       # T_world_base: the arm's base frame in the run's world (real arms)
    xyz: [0.0, 0.0, 0.0]
    rpy_deg: [0.0, 0.0, 0.0]
  ur:                  # ur_rtde
    host: 192.168.1.10
    speed: 0.1           # moveL tool speed (m/s)
    acceleration: 0.3    # moveL tool acceleration (m/s^2)
    stop_deceleration: 2.0
  xarm:                # xarm-python-sdk
    host: 192.168.1.203
    speed_mm_s: 100
    acceleration_mm_s2: 500
    timeout_s: 60.0
  rosbridge:           # roslibpy to rosbridge_server; MoveIt checks the IK
    host: localhost
    port: 9090
    connect_timeout_s: 10.0
    timeout_s: 60.0      # for the IK answer, a pose and the motion's result
    frame_id: base_link  # the arm's base frame: targets are flange poses in it
    topic: /photoagent/target_pose       # geometry_msgs/PoseStamped we publish
    result_topic: /photoagent/result     # std_msgs/String: "succeeded" or why not
    pose_topic: /photoagent/flange_pose  # geometry_msgs/PoseStamped: the flange now
    stop_topic: /photoagent/stop         # std_msgs/Empty
    ik_service: /compute_ik              # moveit_msgs/GetPositionIK
    group: manipulator
    ik_link: tool0
