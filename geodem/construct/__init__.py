"""Building the model: size distributions, packings, bonds, clusters, shapes."""
