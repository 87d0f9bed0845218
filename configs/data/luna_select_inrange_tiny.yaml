# The in-range selection family (issue 10): four worlds drawn INSIDE the training ranges
# (luna_worlds_onesun_tiny.yaml's: crater density 0.5x-4x K, its terrain and sensor ranges),
# under the training sun (30 deg from 90 deg) for map and rover, on world seeds no other
# config renders (1508-1511; training 1000-1307, the other selection families 1500-1507,
# held-out 9000+). The two selection families above are drawn the way the held-out sets are
# (denser worlds, other suns), so a choice made on them alone cannot see what it costs on an
# unseen world like the training ones: the rotation looks chosen on them lost R@1 on the
# held-out in-range reference (README "Turned looks"). This family is that guard for choosing,
# not a held-out set: val zones only, nothing here trains, and no held-out set is read.
# planet-nn generate --config configs/data/luna_select_inrange_tiny.yaml --out data/luna_select_inrange_tiny --workers 2
extends: configs/data/luna_select_tiny.yaml   # its world, rig, val zone, sizes and sensor ranges
seed: 17                           # the family's draws
worlds:
  seed_start: 1508                 # world seeds 1508..1511
  crater_density: [0.5, 4.0]       # x the tiny world's K: the training families' range
  orbital_sun:                     # the training sun, map and rover alike (no rover_sun)
    elevation_deg: [30.0, 30.0]
    azimuth_deg: [90.0, 90.0]
rover_sun: null
