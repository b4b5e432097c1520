"""Generated rigs and takes for the tests and the demo.

* :mod:`sample_rigs.poses` (numpy): the rest poses of the rig variants.
* :mod:`sample_rigs.rigs` (bpy): :func:`~sample_rigs.rigs.build_rig` and
  :func:`~sample_rigs.rigs.key_take`.
* :mod:`sample_rigs.bvh` (numpy): a BVH writer for canonical takes.
"""
