# REAL terrain and its albedo, evaluation only: the Tranquillitatis pit world of
# real_tranquillitatis_pit.yaml, its rover world's albedo taken from the NAC orthoimage
# (the orthoimage over the DTM's shading under the fitted sun, planet_nn/world/dtm.py
# ortho_relative_albedo) instead of the virtual Moon's noise: what the orbiter saw of the
# ground's brightness (metre-scale craters, bright ejecta) is then on the ground the rover sees.
extends: configs/world/real_tranquillitatis_pit.yaml
terrain:
  albedo: ortho
