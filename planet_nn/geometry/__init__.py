"""Geometry: the reprojection of rover views onto the ground."""
