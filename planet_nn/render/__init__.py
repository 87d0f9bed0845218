"""Rendering: the rover cameras' views of a world, and their camera artefacts."""
