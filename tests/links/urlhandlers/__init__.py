"""A URL-handler package for the tests, registered the way the simulator's will be."""
