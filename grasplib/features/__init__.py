"""Grasp features: the 17-filter bank (:mod:`.filters`) and Jiang 2011's rectangle features (:mod:`.jiang`)."""
