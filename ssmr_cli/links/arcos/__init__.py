"""Pioneer ARCOS link: codec (both directions), units per robot subclass, client."""
