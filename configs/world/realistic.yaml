# The tiny world's size and zones with the statistics of real LROC NAC crops
# (`planet-nn realism`, README "How lunar is the virtual Moon?"): a crater law fitted to the
# labelled craters of lroc_nac_crops/train over 4-64 m and to their power spectrum, and an
# orbital sun as low as the crops' mean contrast and shadow share ask. Every changed value is
# written out, so later changes of the defaults never move this world.
seed: 0
size_m: 640.0
craters:
  K: 0.11          # N(>1 m) per m^2 (tiny: 0.0794)
  b: 2.2           # cumulative slope (tiny: 2.0)
  d_min_m: 1.0
  d_min_fine_m: 0.2
  d_max_m: 100.0
  fresh_fraction: 0.15
rocks:
  k: 0.02
  ejecta_k: 0.2
relief:
  amplitude_m: 3.0
  wavelength_max_m: 400.0
  wavelength_min_m: 4.0
zones:
  margin_m: 60.0
  gap_m: 20.0
  train_m: 250.0
  val_m: 120.0
  test_m: 120.0
sun:
  elevation_deg: 20.0   # (tiny: 30)
  azimuth_deg: 90.0
orbital:
  res_m: 0.22
  bits: 8
dem_res_m: 1.0
preview_res_m: 1.0
zone_map_margin_m: 50.0
