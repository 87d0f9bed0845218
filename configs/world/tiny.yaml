# A tiny world for tests and quick runs on 2 CPU cores: 640 m square, zones of 250/120/120 m.
seed: 0
size_m: 640.0
craters:
  K: 0.0794        # 10^-1.1 per m^2: mare equilibrium at metre scales (Trask 1966)
  b: 2.0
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
  elevation_deg: 30.0
  azimuth_deg: 90.0
orbital:
  res_m: 0.22
  bits: 8
dem_res_m: 1.0
preview_res_m: 1.0
zone_map_margin_m: 50.0
