"""planet_nn: absolute localisation of a lunar rover by learned orbital-map matching."""

from planet_nn.errors import PlanetNNError

__version__ = "0.1.0"
__all__ = ["PlanetNNError", "__version__"]
