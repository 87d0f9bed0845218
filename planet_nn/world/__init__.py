"""The virtual Moon: terrain (craters, rocks, regolith, albedo), zones, orbital maps and the twin world."""
