"""Localisation search: candidate grids, the map index, sliding-window and hybrid search."""
