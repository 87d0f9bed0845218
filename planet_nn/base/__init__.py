"""The leaves every room shares: sun, photometry, terrain rasters, map georeference, camera rig.

Below world and render in the data flow: these modules import only the foundation
(errors, config, fileio). Kept empty so the no-torch runtime can import ``base.mapgeo``.
"""
