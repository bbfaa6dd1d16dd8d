"""Real-data readers and writers: the Cornell grasping dataset layout, Jacquard samples, and k-fold splits.

:mod:`~grasplib.datasets.cornell` reads (and, through :mod:`~grasplib.datasets.cornell_write`, writes) any folder in
the Cornell layout ``ROOT/NN/pcdNNNN*``, its point clouds parsed by :mod:`~grasplib.datasets.cornell_pcd`;
:mod:`~grasplib.datasets.jacquard` reads Jacquard views; :mod:`~grasplib.datasets.depth_files` reads the depth files
of cameras (16-bit PNG, ``.npy``, point clouds) for ``detect``; :mod:`~grasplib.datasets.splits` makes deterministic
image-wise and object-wise k-fold splits; :mod:`~grasplib.datasets.inspect` is ``python -m grasplib inspect``.
Every reader returns :class:`grasplib.frame.Frame` objects.
"""
