"""Simulation: the PyBullet world, the object catalogue, scenes, rendering with a sensor model, physics
labelling and the dataset build; the robot trials build on these."""
