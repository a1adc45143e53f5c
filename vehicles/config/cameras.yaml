# Cameras of the simulated Girona 500 and how the stub renders them.
#
# Intrinsics are pinhole, square pixels, principal point at the image centre, no distortion (the stub
# renders undistorted images; a real camera would be rectified first). Sources per value below.

front:                   # forward-looking camera that sees the textured panel (paper sec. III)
  rate_hz: 5.0           # docs/parameters.md, "Cameras": front camera 5-10 Hz
  width: 640             # the Stonefish scenario has 1360 x 1024; we render 640 x 480 to keep the simulation
  height: 480            #   fast (this project's choice); the field of view is kept
  hfov_deg: 55.0         # docs/parameters.md: 55 deg horizontal field of view
  calibration_error:     # this unit's residual calibration errors: the stub renders with them, the detectors
                         # assume the nominal values above and layout.yaml's mount (docs/stub.md). Assumptions:
    focal_rel: 0.005     #   0.5 % focal error (an in-water checkerboard calibration through a flat port)
    principal_point_px: [2.0, -1.5]      #   a few pixels of principal point
    mount_position_m: [0.004, -0.003, 0.005]   # mount measured to about 5 mm ...
    mount_rpy_rad: [0.003, -0.004, 0.005]      # ... and 0.2-0.3 deg (hand-eye calibration residual)

stereo:                  # down-looking stereo pair (each camera) for valve, connector and jaw marker (sec. V)
  rate_hz: 3.0           # this project's choice: 2-5 Hz, the paper notes the valve detector runs slowly
  width: 640             # this project's choice, as the front camera
  height: 480
  hfov_deg: 65.0         # this project's choice: at ~0.55 m the view is ~0.70 m x 0.51 m, enough for the
                         #   valve (y -0.12), the connector (y +0.12) and the marker with margin
  calibration_error:     # the pair's residual calibration errors (the same kind as the front camera's): the stub
                         # renders with them and its modelled detections follow them, the detectors and the
                         # stack assume the nominal values above and layout.yaml's mount and baseline
                         # (docs/stub.md). Assumptions:
    focal_rel: -0.003    #   0.3 % focal error, both cameras (a pair calibrated in water together, through a
                         #   flat port; a little better than the single front camera's 0.5 %)
    principal_point_px: [-1.5, 2.0]      #   a few pixels of principal point, both cameras (rectified pair)
    baseline_m: 0.00012  #   0.1 % of the 0.12 m baseline (the order of a checkerboard stereo calibration's
                         #   extrinsic residual; docs/stub.md has what 0.5 % does)
    mount_position_m: [-0.004, 0.005, 0.003]   # the rig's mount on the vehicle: 3-5 mm per axis (7 mm) ...
    mount_rpy_rad: [-0.004, 0.005, 0.003]      # ... and 0.2-0.3 deg per axis (0.4 deg); the stack's jaw-marker
                         #   calibration (paper eq. 12) estimates the camera-to-arm transform and so absorbs this

underwater:              # how a rendered image is made to look underwater (this project's choice: a simple
                         # Jaffe-McGlamery-style model, direct attenuation plus backscatter, see render.py)
  attenuation_per_m: [0.06, 0.05, 0.25]   # B, G, R beam attenuation; clear tank water: red is lost first
                                          #   (order of Jerlov type I-II water; chosen, not measured)
  veiling_bgr: [70.0, 55.0, 20.0]         # backscatter / water colour seen at infinite distance (0..255)
  light_gain: 1.1                         # brightness of the object lit by the vehicle's lamps at 1 m
  light_falloff_m: 6.0                    # lamp illumination ~ 1 / (1 + (d / light_falloff_m)^2)
  vignetting: 0.45                        # relative brightness lost at the image corners (lamp cone)
  blur_sigma_px: 0.7                      # optical blur (Gaussian), scattering at small angles
  noise_std: 3.0                          # sensor noise, std in 8-bit grey levels

panel_detector:          # ORB panel detection (paper sec. III); values are this project's choices, tuned
                         # on rendered images at 0.4-7 m so that accuracy holds and a frame takes < 16 ms
  n_features: 300        # ORB keypoints per image (the paper gives no number; fewer is faster)
  scale_factor: 1.2      # ORB pyramid ratio (OpenCV's default)
  n_levels: 6            # ORB pyramid levels on the image
  patch_size_px: 31      # ORB descriptor patch (and border) size, OpenCV's default
  fast_threshold: 12     # lower than OpenCV's 20: the underwater look lowers contrast
  template_features: 2400          # over all template scales (matching cost grows with it)
  template_scales: [1.0, 0.5, 0.25, 0.125]  # template sizes: close up ... far (panel ~60 px wide at 8 m)
  template_levels: 4               # ORB pyramid levels at each template scale
  template_scale_margin: 1.3       # with a region hint, match only template scales whose size can meet the
                                   #   panel's expected size through both pyramids, within this factor
  ratio: 0.8             # Lowe's ratio test (Lowe 2004 recommends 0.8)
  ransac_threshold_px: 3.0
  ransac_iterations: 2000
  min_inliers: 20        # fewer homography inliers than this: no detection
  full_quality_inliers: 120        # Detection.quality = min(1, inliers / this)
  min_outline_area_px: 1500        # projected texture outline smaller than this: implausible (~8 m)
  max_outline_side_ratio: 8.0      # outline sides more unequal than this: degenerate homography
  max_reprojection_rms_px: 2.0
  min_distance_m: 0.3    # accepted range of the panel (task envelope; ~8 m is beyond the tank's visibility)
  max_distance_m: 8.0
  max_incidence_deg: 75  # angle between the viewing ray and the panel normal
  roi_margin_px: 40      # a region hint is grown by this before searching
  pixel_noise_floor_px: 0.5        # lower bound on the residual std used in the covariance
  covariance_inflation: 4.0        # residual-based covariances are optimistic (correlated matches, blur)
  ecc_refinement: true             # dense ECC alignment after the feature fit: sub-pixel, several times more
                                   #   accurate in rotation than the ORB keypoints (quantised by the pyramids)
  ecc_max_template_px: 150         # template mip level at most this wide (100 px here): fast, accurate
  ecc_iterations: 10
  ecc_gauss_filter_px: 1           # no extra smoothing: the images are already blurred
  ecc_whole_min_correlation: 0.85  # aligning the whole texture: below this, something hides part of it,
                                   #   so align on disks around the matched features instead
  ecc_min_correlation: 0.85        # on the disks: below this, keep the feature pose
  ecc_max_corner_shift_px: 4.0     # refinement may move the matched region's corners at most this far
  ecc_mask_radius_fraction: 0.12   # ECC uses disks of this x sqrt(area of the features' hull) around them
  ecc_min_grid_points: 6           # texture grid points (10 x 8) in the matched region needed for the pose
  max_unrefined_tilt_std_deg: 4.0  # without the refinement, drop a pose whose tilt std exceeds this (a
                                   #   mostly hidden panel); refined poses at 6-7 m have up to ~5 deg
  ecc_covariance_factor: 0.25      # a refined pose's covariance is the feature fit's times this: measured
                                   #   on rendered images at 1-7 m, refined errors are ~1/3 of the feature
                                   #   fit's inflated std; this still leaves the std ~1.4 x the rms error
  partial_view_rotation_std_floor_deg: 3.0   # when the texture runs off the image (closer than ~1.3 m the
                                   #   0.8 m panel overflows the 55 deg view), the tilt stds are raised to
                                   #   at least this, and the refinement's factor is not applied: measured
                                   #   on rendered images at 0.6 m, tilt errors of 1-6 deg (std ~2.7 deg)
                                   #   against residual-based stds of ~0.1 deg

modelled:                # the modelled perception mode (fast Monte Carlo, no images): same visibility rules
                         # as the image mode, Gaussian pose noise in the camera frame. Noise std at distance d
                         # = std * (d / reference_distance_m) ** distance_exponent.
  panel:                 # noise, bias and reported stds: fitted to the image-mode detector on rendered images
                         # by `python -m iauv.tools.perception_calibration --samples 6` (seed 0; 360
                         # samples over 1.5-5.5 m, 0-40 deg incidence, 0-0.15 m aim offsets, image noise
                         # 3 and 6), checked on other views by tests/test_perception_calibration.py
    position_std_m: [0.00017, 0.00013, 0.00092]  # camera x, y, z (z along the optical axis) at 2 m
    rotation_std_rad: [0.00155, 0.00220, 0.00036]  # about camera x, y (tilts), z at 2 m
    reference_distance_m: 2.0
    distance_exponent: 1.0  # unused: distance_exponents below
    distance_exponents: [-0.26, -0.37, 1.09, 0.71, 0.77, 0.38]   # fitted per axis
    depth_bias_m: 0.00136   # fitted: the detector reports the panel 1.4 mm too far at 2 m ...
    depth_bias_exponent: 1.5   # ... growing as d^1.5 (7 mm at 6 m)
    reported_position_std_m: [0.00030, 0.00025, 0.00442]   # fitted: the stds the image detector reports
    reported_rotation_std_rad: [0.00677, 0.00608, 0.00164]  #   from its residuals (2-5 x its real error)
    reported_distance_exponent: 1.66
    min_distance_m: 0.3    # as the image mode's plausibility range (cameras.yaml panel_detector)...
    max_distance_m: 6.5    # ...but capped where the image-mode detector stops finding the panel (6-7 m)
    min_visible_fraction: 0.5   # of the texture in the image: the image mode copes with half of it hidden
    min_image_coverage: 0.5     # ...or, close up, the texture fills half of the image
    max_incidence_deg: 70
    edge_margin_px: 0
    dropout_probability: 0.02   # this project's choice: an occasional missed frame
    nominal_inliers: 150        # image mode: ~150 homography inliers up to 2 m, then 114, 77, 60, 38, 21
    inliers_zero_distance_m: 7.5  #   at 3, 4, 5, 6, 7 m: about linear, reaching zero near 7.5 m
  valve:                 # paper sec. VIII: repeatability 0.57 mm mean, 0.53 mm std (static test, ~0.55 m)
    position_std_m: [0.0005, 0.0005, 0.0008]
    rotation_std_rad: [0.01, 0.01, 0.01]
    reference_distance_m: 0.55
    distance_exponent: 2.0
    min_distance_m: 0.2    # this project's choice: the stereo working range
    max_distance_m: 1.5
    min_visible_fraction: 1.0   # all three painted ends in both images
    max_incidence_deg: 70
    edge_margin_px: 12     # about a mark's radius in pixels at 0.55 m: a mark cut by the border is lost
    dropout_probability: 0.1    # paper: colour detection suffered from light changes and occlusions
  connector:             # the panel's marker beside the connector; paper sec. VIII: ARMarker 0.9 mm mean,
    position_std_m: [0.0006, 0.0006, 0.0012]  #   0.79 mm std
    rotation_std_rad: [0.01, 0.01, 0.01]
    reference_distance_m: 0.55
    distance_exponent: 2.0
    min_distance_m: 0.1
    max_distance_m: 2.0
    min_visible_fraction: 1.0   # all four corners in the image
    max_incidence_deg: 65
    edge_margin_px: 4
    dropout_probability: 0.03   # paper: markers "worked out of the box", more robust than colour
  jaw_marker:            # as the panel marker (same detector); closer to the camera, hence a little better
    position_std_m: [0.0005, 0.0005, 0.001]
    rotation_std_rad: [0.01, 0.01, 0.01]
    reference_distance_m: 0.45
    distance_exponent: 2.0
    min_distance_m: 0.1
    max_distance_m: 2.0
    min_visible_fraction: 1.0
    max_incidence_deg: 65
    edge_margin_px: 4
    dropout_probability: 0.03
