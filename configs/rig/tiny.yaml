# The thesis rig at 256 x 144 px, sized for 2 CPU cores.
# Every field must be stated: a rig file is a calibration, nothing defaults silently.
# Angles in degrees; yaw clockwise from the rover heading, tilt down positive.
mast_height_m: 2.0          # mast head above the ground under the rover, metres (ExoMars-like)
views:
  - name: front
    yaw_deg: 0.0
    tilt_deg: 15.0            # 15 deg down (thesis 4.3.1.1)
    hfov_deg: 90.0
    vfov_deg: 50.6
    width_px: 256
    height_px: 144
    offset_m: [0.0, 0.0, 0.0]  # camera centre from the mast head (right, forward, up), metres
    distortion: {k1: 0.0, k2: 0.0, k3: 0.0, p1: 0.0, p2: 0.0}
  - name: right
    yaw_deg: 90.0
    tilt_deg: 15.0            # 15 deg down (thesis 4.3.1.1)
    hfov_deg: 90.0
    vfov_deg: 50.6
    width_px: 256
    height_px: 144
    offset_m: [0.0, 0.0, 0.0]  # camera centre from the mast head (right, forward, up), metres
    distortion: {k1: 0.0, k2: 0.0, k3: 0.0, p1: 0.0, p2: 0.0}
  - name: rear
    yaw_deg: 180.0
    tilt_deg: 15.0            # 15 deg down (thesis 4.3.1.1)
    hfov_deg: 90.0
    vfov_deg: 50.6
    width_px: 256
    height_px: 144
    offset_m: [0.0, 0.0, 0.0]  # camera centre from the mast head (right, forward, up), metres
    distortion: {k1: 0.0, k2: 0.0, k3: 0.0, p1: 0.0, p2: 0.0}
  - name: left
    yaw_deg: 270.0
    tilt_deg: 15.0            # 15 deg down (thesis 4.3.1.1)
    hfov_deg: 90.0
    vfov_deg: 50.6
    width_px: 256
    height_px: 144
    offset_m: [0.0, 0.0, 0.0]  # camera centre from the mast head (right, forward, up), metres
    distortion: {k1: 0.0, k2: 0.0, k3: 0.0, p1: 0.0, p2: 0.0}
