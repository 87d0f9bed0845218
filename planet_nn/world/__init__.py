"""The virtual Moon's terrain: craters, rocks, regolith, albedo, zones and the twin world."""
