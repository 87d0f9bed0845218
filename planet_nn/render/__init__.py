"""Rendering: cameras, lunar photometry, orbital images and rover-camera views."""
