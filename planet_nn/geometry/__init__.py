"""Geometry: map georeferencing and the reprojection of rover views onto the ground."""
