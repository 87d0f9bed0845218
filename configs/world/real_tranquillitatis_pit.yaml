# REAL terrain, evaluation only: the LROC NAC Tranquillitatis pit (8.33 N, 33.22 E), 514 m
# square. Height = the NAC DTM (2 m/px, smoothed over 2 m, the pit kept as a hole at the
# DTM's 0 m) + procedural sub-DTM detail: micro-relief 0.05-2 m, craters 0.2-2 m, rocks
# 0.1-1.5 m (seed below). The orbital map is the NAC orthoimage M152662021 (0.5 m/px).
# planet-nn world --config configs/world/real_tranquillitatis_pit.yaml --out worlds/real_pit
seed: 0
size_m: 514.0                      # the footprint: world x east, y north in [0, 514] m
terrain:
  dem: ../shared/realdata/lroc_tranquillitatis_pit/NAC_DTM_TRANQPIT1_E080N0330_257x257+7903+1406.png
  ortho: ../shared/realdata/lroc_tranquillitatis_pit/NAC_DTM_TRANQPIT1_M152662021_50CM_1024x1024+31613+5622.png
  dem_range_m: 119.0               # 0..255 -> 0..119 m (model.sdf <size> z)
  footprint_m: 514.0
  nodata_value: 0                  # the pit interior (DTM and orthoimage)
  smooth_sigma_m: 2.0              # removes the 0.47 m terraces of the 8-bit DTM
  keep_out_m: 5.0                  # no rover within 5 m of the pit
  test_zone_m: 300.0               # one zone, centred: x, y in [107, 407] m, the pit inside
craters:                           # sub-DTM detail only: what the 0.5 m orthoimage barely resolves
  K: 0.0794                        # the procedural Moon's mare equilibrium (tiny.yaml)
  b: 2.0
  d_min_m: 1.0
  d_min_fine_m: 0.2
  d_max_m: 2.0                     # <= 4 orthoimage pixels; larger craters come from the DTM/ortho
  fresh_fraction: 0.15
rocks:
  k: 0.01                          # plains; the ejecta rule needs fresh craters >= 10 m: none here
  d_max_m: 1.5
  ejecta_k: 0.2
micro:
  amplitude_m: 0.04
  wavelength_max_m: 2.0
  wavelength_min_m: 0.05
sun:                               # the orthoimage's (M152662021) sun: not in the repo, so
  elevation_deg: 45.0              # ASSUMED: the DTM-shading fit barely tells elevations apart
  azimuth_deg: 255.0               # ESTIMATED: `python -m planet_nn.world.dtm CONFIG`, r 0.44 vs 0.06 at 165 deg
orbital:
  res_m: 0.5                       # the orthoimage's 0.502 m resampled to 0.5 m
  bits: 8
dem_res_m: 2.0                     # the DTM's own grid
preview_res_m: 1.0
zone_map_margin_m: 50.0
