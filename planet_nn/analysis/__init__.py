"""Analyses of real and synthetic rasters: co-registration of two rasters of one place, and
the realism report (synthetic orbital maps against real LROC NAC crops)."""
