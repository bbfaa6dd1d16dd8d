"""Simulation: the PyBullet world, the object catalogue, scenes, rendering with a sensor model, physics
labelling and the dataset build (issue #3); robot trials build on these (issue #5)."""
