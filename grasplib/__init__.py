"""grasplib — classic grasp detection from RGB-D images, reproducing Jiang 2011, Zhang 2019, Le 2010, Saxena 2008.

Modules: :mod:`rectangles` (the geometry convention), :mod:`camera`, :mod:`metrics`, :mod:`frame`,
:mod:`datasets` (Cornell, Jacquard, splits), :mod:`figures`, :mod:`paths`; the methods build on these.
"""

__version__ = "0.1.0"
