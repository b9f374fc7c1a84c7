"""geodem: bonded-particle discrete element models of rock and railway ballast."""
__version__ = "0.1.0"
