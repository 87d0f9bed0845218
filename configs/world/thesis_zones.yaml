# The thesis's zones (section 4.3.1.1: 2.05 km train, 1.05 km val, 1.05 km test) in a world
# only as large as they need: 100 m margin + 2,050 m train + 50 m gap + 1,050 m val/test +
# 100 m margin = 3.35 km square. Terrain, craters and sun as configs/world/thesis.yaml.
# Used by configs/data/luna_cpu.yaml (issue 11); the 8 km thesis.yaml world is for GPUs.
seed: 0
size_m: 3350.0
craters:
  K: 0.0794        # 10^-1.1 per m^2: mare equilibrium at metre scales (Trask 1966)
  b: 2.0
  d_min_m: 1.0
  d_max_m: 500.0
  fresh_fraction: 0.15
rocks:
  k: 0.02
  ejecta_k: 0.2
relief:
  amplitude_m: 8.0
  wavelength_max_m: 2000.0
  wavelength_min_m: 4.0
albedo:
  wavelength_m: 600.0
zones:
  margin_m: 100.0
  gap_m: 50.0
  train_m: 2050.0
  val_m: 1050.0
  test_m: 1050.0
sun:
  elevation_deg: 30.0
  azimuth_deg: 90.0
orbital:
  res_m: 0.22
  bits: 8
rover:
  cache_tiles: 256
dem_res_m: 1.0
preview_res_m: 8.0
zone_map_margin_m: 50.0
