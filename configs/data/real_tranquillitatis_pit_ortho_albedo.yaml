# REAL terrain and texture, EVALUATION ONLY: real_tranquillitatis_pit.yaml with the rover world's
# albedo from the NAC orthoimage (configs/world/real_tranquillitatis_pit_ortho_albedo.yaml), the
# same 150 places, rig, squares and artefacts. Rover views rendered on the
# LROC NAC Tranquillitatis pit DTM (+ procedural sub-DTM detail, see the world config) and
# the NAC orthoimage as the orbital map; the twin world from the DTM + orthoimage alone.
# planet-nn generate --config configs/data/real_tranquillitatis_pit_ortho_albedo.yaml --out data/real_tranquillitatis_pit_ortho_albedo
# Everything but the world is luna_tiny's (rig, 50 m / 224 px squares, artefacts, fixed
# heading), so its numbers sit beside the procedural test zone's.
seed: 13
world: configs/world/real_tranquillitatis_pit_ortho_albedo.yaml
world_overrides: []
rig: configs/rig/tiny.yaml         # 4 views, 256 x 144 px, 90 x 50.6 deg, 2 m mast, 15 deg down
zones:
  test: 150                        # the 300 m zone around the pit, none within 5 m of it
shard_size: 25                     # locations per shard file
square_m: 50.0                     # top-down and orbital crop side, metres
image_px: 224                      # 0.223 m/px as luna_tiny (the orthoimage is 0.5 m/px, upsampled)
orbital_margin_m: 50.0
location_margin_m: 25.0            # the whole 50 m square stays inside the zone
random_yaw: false                  # heading known and fixed (thesis 4.3.1.1): views always face north
twin_dem_res_m: 2.0                # the twin's DEM is the DTM on its own 2 m grid (no sub-DTM detail)
twin_supersample: 1
twin_far_margin_m: 300.0
twin_far_res_m: 1.0
twin_batch: 16
render: {}
artefacts:                         # rover views only (thesis 2.2.4), as luna_tiny
  noise: {probability: 1.0}
  vignetting: {probability: 0.5}
  blur: {probability: 0.3}
  exposure: {probability: 0.5}
reproject: {}
device: cpu
eval_only: true                    # evaluation only: trainers refuse this data
rover_sun: null                    # the rover sees the orbital (orthoimage's estimated) sun
rover_blocks: {side_m: 50}         # 0.05 m near field per 50 m block, not over the whole 514 m
